//! RFPA-type elastic-brittle damage (Zhu & Tang 2004) **\[reconstructed\]**, REFERENCE §3.
//!
//! Each particle carries a scalar damage D ∈ [0, 1] that never decreases, and an *effective*
//! (undamaged-configuration) stress σ̃ = −p̃I + S̃ integrated with the undamaged moduli. The
//! nominal stress is σ = −p I + (1 − D) S̃ with p = (1 − D) p̃ in tension and, with
//! `DamageConfig::unilateral` (default **true**, \[reconstructed\]), p = p̃ in compression
//! (closed cracks carry pressure). The criterion is evaluated on σ̃ = σ/(1 − D) — the
//! "damaged configuration" of seed 000 Fig. 1b.
//!
//! Branches (tension first), with strains measured as equivalent uniaxial strains of the
//! effective stress (ε = σ̃/E_i, \[reconstructed\]):
//! * **tension**: when the most tensile effective principal stress reaches σt:
//!   ε̄/εt0 = σ̃t/σt, D = 1 − λ εt0/ε̄ for 1 ≤ ε̄/εt0 < η, D = 1 for ε̄/εt0 ≥ η
//!   (η = `ultimate_tensile_ratio`, default 5; λ = `residual`, default 0.1);
//! * **shear/compression**: when the strength criterion is met by σ̃, the major principal
//!   strain ε1 = (σ̃1 − ν(σ̃2 + σ̃3))/E_i is recorded at the first failure as εc0, then
//!   D = 1 − λ εc0/ε1.
//!
//! A particle counts as *cracked* once D ≥ `crack_damage` (default 0.95).
//!
//! **Softening** (`DamageConfig::softening`, \[reconstructed\]). Both branches above are the
//! RFPA elastic-brittle law (`Softening::Drop`, default): at the threshold the particle's
//! stress drops to λ times its peak at once. With `Softening::Linear { strain_ratio: κ }` the
//! particle's uniaxial response (r = ε/ε0 on either branch) follows
//! σ/σ_peak = g(r) = max(λ, 1 − (1 − λ)(r − 1)/(κ − 1)), so D = 1 − g(r)/r rises from 0 at
//! r = 1 (no jump) and joins the drop law's 1 − λ/r at r = κ. This is the bilinear
//! (linear strain-softening) stress–strain curve common in continuum damage models, applied
//! per particle and not regularised by a fracture energy: the softening strain is a material
//! constant, so the energy dissipated in a damage zone scales with the particle size.

use crate::criterion::StrengthCriterion;
use saxum_core::CrackMode;

/// Damage at equivalent tensile strain ratio ε̄/εt0 (`ratio`): 0 below 1, 1 − λ/ratio up to η,
/// 1 beyond.
#[inline]
pub fn tensile_damage(ratio: f64, residual: f64, ultimate: f64) -> f64 {
    if ratio < 1.0 {
        0.0
    } else if ratio < ultimate {
        1.0 - residual / ratio
    } else {
        1.0
    }
}

/// Damage of the shear branch: 1 − λ εc0/ε1 (0 when ε1 ≤ 0).
#[inline]
pub fn shear_damage(eps_c0: f64, eps1: f64, residual: f64) -> f64 {
    if eps1 <= 0.0 || eps_c0 <= 0.0 {
        return 0.0;
    }
    (1.0 - residual * eps_c0 / eps1).clamp(0.0, 1.0)
}

/// Damage of the linear-softening law at strain ratio r = ε/ε0 ≥ 1 with residual λ and
/// softening ratio κ > 1: D = 1 − g(r)/r, g(r) = max(λ, 1 − (1 − λ)(r − 1)/(κ − 1)).
/// 0 below r = 1.
#[inline]
pub fn linear_softening_damage(ratio: f64, residual: f64, kappa: f64) -> f64 {
    if ratio.is_nan() || ratio <= 1.0 {
        return 0.0;
    }
    let g = (1.0 - (1.0 - residual) * (ratio - 1.0) / (kappa - 1.0)).max(residual);
    (1.0 - g / ratio).clamp(0.0, 1.0)
}

/// The damage law of one simulation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DamageLaw {
    /// Residual strength coefficient λ.
    pub residual: f64,
    /// η = εtu/εt0.
    pub ultimate: f64,
    /// Damage at which a particle counts as cracked.
    pub crack_damage: f64,
    /// Closed cracks carry pressure at the undamaged bulk modulus.
    pub unilateral: bool,
    /// Softening ratio κ = ε_r/ε0 of the linear-softening branch; 1 (or less) is the RFPA
    /// drop.
    pub softening: f64,
}

impl DamageLaw {
    /// One damage update. `s` are the effective principal stresses (compression positive,
    /// sorted), `young`, `nu` the particle's moduli, `scale` its strength factor, `eps_c0` the
    /// stored compressive threshold strain (0 until the first shear failure). Returns the new
    /// damage (≥ `d`) and the branch that raised it.
    #[inline]
    pub fn update(
        &self,
        d: f64,
        s: [f64; 3],
        young: f64,
        nu: f64,
        crit: &dyn StrengthCriterion,
        scale: f64,
        eps_c0: &mut f64,
    ) -> (f64, Option<CrackMode>) {
        let ft = crit.tensile_strength() * scale;
        let st = -s[2];
        if st > 0.0 && st >= ft {
            let ratio = if ft > 0.0 { st / ft } else { f64::INFINITY };
            let dn = if ratio >= self.ultimate {
                1.0
            } else if self.softening > 1.0 {
                linear_softening_damage(ratio, self.residual, self.softening)
            } else {
                tensile_damage(ratio, self.residual, self.ultimate)
            };
            if dn > d {
                return (dn, Some(CrackMode::Tensile));
            }
            return (d, None);
        }
        if crit.shear_failure(s, scale) {
            let mut eps1 = (s[0] - nu * (s[1] + s[2])) / young;
            if eps1 <= 0.0 {
                eps1 = s[0].max(0.0) / young;
            }
            if *eps_c0 <= 0.0 {
                *eps_c0 = eps1;
            }
            let dn = if self.softening > 1.0 {
                linear_softening_damage(eps1 / *eps_c0, self.residual, self.softening)
            } else {
                shear_damage(*eps_c0, eps1, self.residual)
            };
            if dn > d {
                return (dn, Some(CrackMode::Shear));
            }
        }
        (d, None)
    }
}
