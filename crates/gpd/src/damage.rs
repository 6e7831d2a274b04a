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
//! A particle counts as *cracked* once D ≥ `crack_damage` (default 0.95), or with the
//! crack-band law at the end of its softening ([`DamageLaw::cracked`]).
//!
//! **Softening** (`DamageConfig::softening`, \[reconstructed\]). Both branches above are the
//! RFPA elastic-brittle law (`Softening::Drop`, default): at the threshold the particle's
//! stress drops to λ times its peak at once. The linear law replaces the drop by a linear fall
//! of the particle's uniaxial response (r = ε/ε0 on either branch):
//! σ/σ_peak = g(r) = max(λ, 1 − (1 − λ)(r − 1)/(κ − 1)), so D = 1 − g(r)/r rises from 0 at
//! r = 1 (no jump) and joins the drop law's 1 − λ/r at r = κ. Its softening ratio κ is set
//! one of two ways:
//!
//! * **crack band** (`Linear(fracture_energy: G_f, compressive_fracture_energy: G_c)`; Bažant
//!   & Oh 1983, "Crack band theory for fracture of concrete", Matériaux et Constructions 16,
//!   155–177): κ follows from a fracture energy G per unit crack area and the band width
//!   h = n_b·s_i ([`CrackBand`]; s_i = V_i^(1/d) the particle's cell size, n_b = `band_width`,
//!   default 2: a crack opens between two cracked particles, so the narrowest band that opens
//!   is two rows), so that the band dissipates G per unit area whatever the resolution. The
//!   energy a particle dissipates per unit volume along g(r) to the end of the softening (the
//!   work of the loading path less the energy λσp·κε0/2 still stored at r = κ) is
//!   σp·ε0·(κ − λ)/2 (σp = E ε0 the peak, λ the residual of the branch); setting
//!   h·σp·ε0·(κ − λ)/2 = G gives
//!   κ = λ + 2 G E/(σp² h).
//!   On the **tensile** branch the stress falls to zero (λ = 0: an open tensile crack carries
//!   no tension), σp = σt·w_S the particle's tensile strength, so ε_u = κ ε0 = 2 G_f/(σt h)
//!   and D = 1 from there on (`ultimate_tensile_ratio` does not apply). On the
//!   **shear/compression** branch the stress falls to the residual λ·σp (friction of the
//!   crushed zone) with σp = E_i εc0 (εc0 the strain at its first failure, so κ depends on
//!   the confinement through εc0) and G = G_c, the energy dissipated to the end of the
//!   softening; D = 1 − λ/r beyond, as in the drop law. The relation is that of the
//!   equivalent uniaxial law; the energy the solver books (`solver/energy.rs`) equals it in
//!   uniaxial stress and differs from it by the stress-state factor of the released energy
//!   (the unilateral law releases only the deviatoric share in compression), which does not
//!   depend on h, so the dissipation per unit band area does not depend on the resolution.
//!   A particle of this law is cracked when its softening is complete (D = 1 in tension, the
//!   residual reached in shear): with a large κ the secant damage D = 1 − g/r passes
//!   `crack_damage` long before (D = 0.95 at r ≈ 17 for κ = 100, where the particle still
//!   carries 84 % of its peak and has dissipated a sixth of its energy).
//!   **Snap-back limit**: κ must exceed 1 (the softening strain above the threshold strain;
//!   h < 2E·G/((1 − λ)σp²), twice Hillerborg's characteristic length on the tensile branch).
//!   The scene validation refuses a specimen whose largest cell is beyond it for the mean
//!   material (`GpdConfig::validate_geometry`); a particle beyond it through its Weibull
//!   draws, or on the shear branch through a large εc0 under confinement, takes the drop
//!   (κ = 1), the least dissipative local law without snap-back, and dissipates
//!   σp ε0 (1 − λ)/2 per unit volume, more than G/h; `saxum info` reports how many tensile
//!   branches start at that limit.
//! * **per particle** (`Linear(strain_ratio: κ)`): κ a material constant, the same on both
//!   branches, not regularised: the energy dissipated in a damage band scales with the
//!   particle size.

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

/// The fracture energies and band width of the crack-band softening law (module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrackBand {
    /// Tensile fracture energy G_f (J/m²).
    pub tensile: f64,
    /// Fracture energy of the shear/compression branch G_c (J/m²): the energy dissipated to
    /// the end of its softening, where the residual is reached.
    pub compressive: f64,
    /// Width of the damage band in cell sizes, n_b (h = n_b·s_i).
    pub width: f64,
}

impl CrackBand {
    /// The softening ratio κ = λ + 2 G E/(σp² h) of a branch with fracture energy `g`
    /// (J/m²), residual `residual`, peak stress `peak` (Pa), modulus `young` (Pa) and band
    /// width `h` (m); ∞ for a branch of no strength (σp = 0).
    #[inline]
    pub fn ratio(g: f64, residual: f64, peak: f64, young: f64, h: f64) -> f64 {
        residual + 2.0 * g * young / (peak * peak * h)
    }

    /// κ_t = 2 G_f E/(σt² h) of the tensile branch (ε_u/ε0) of a particle of cell size
    /// `cell` (h = n_b·cell).
    #[inline]
    pub fn tensile_ratio(&self, tensile_strength: f64, young: f64, cell: f64) -> f64 {
        Self::ratio(
            self.tensile,
            0.0,
            tensile_strength,
            young,
            self.width * cell,
        )
    }

    /// κ_c = λ + 2 G_c E/(σp² h) of the shear branch with residual λ and peak σp = E·εc0 of
    /// a particle of cell size `cell`.
    #[inline]
    pub fn shear_ratio(&self, residual: f64, young: f64, eps_c0: f64, cell: f64) -> f64 {
        Self::ratio(
            self.compressive,
            residual,
            young * eps_c0,
            young,
            self.width * cell,
        )
    }
}

/// The per-particle constants the damage law reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Young's modulus E_i (Pa).
    pub young: f64,
    /// Strength factor w_S (multiplies σc, c and σt).
    pub strength: f64,
    /// Cell size s_i = V_i^(1/d) (m).
    pub size: f64,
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
    /// Softening ratio κ = ε_r/ε0 of the per-particle linear-softening law; 1 (or less) is
    /// the RFPA drop. Not used with `crack_band`.
    pub softening: f64,
    /// The fracture energies of the crack-band law; None: `softening` applies.
    pub crack_band: Option<CrackBand>,
}

impl DamageLaw {
    /// Whether a particle of damage `d` (compressive threshold strain `eps_c0`, constants `p`)
    /// counts as cracked: d ≥ `crack_damage`; with the crack-band law when the softening of
    /// a branch is complete, d = 1 (the tensile branch at ε_u, or a shear branch without
    /// residual) or d ≥ 1 − λ/κ_c on the shear branch (the residual reached), so that a
    /// cracked pair drops out only when its particles carry no more than the residual and have
    /// dissipated their fracture energy.
    #[inline]
    pub fn cracked(&self, d: f64, eps_c0: f64, p: Site) -> bool {
        let Some(band) = &self.crack_band else {
            return d >= self.crack_damage;
        };
        if d >= 1.0 {
            return true;
        }
        if eps_c0 <= 0.0 || self.residual <= 0.0 {
            return false;
        }
        let kappa = band.shear_ratio(self.residual, p.young, eps_c0, p.size);
        d >= 1.0 - self.residual / kappa.max(1.0)
    }

    /// One damage update. `s` are the effective principal stresses (compression positive,
    /// sorted), `p` the particle's constants, `nu` its Poisson's ratio, `eps_c0` the stored
    /// compressive threshold strain (0 until the first shear failure). Returns the new damage
    /// (≥ `d`) and the branch that raised it.
    #[inline]
    pub fn update(
        &self,
        d: f64,
        s: [f64; 3],
        p: Site,
        nu: f64,
        crit: &dyn StrengthCriterion,
        eps_c0: &mut f64,
    ) -> (f64, Option<CrackMode>) {
        let (young, scale) = (p.young, p.strength);
        let ft = crit.tensile_strength() * scale;
        let st = -s[2];
        if st > 0.0 && st >= ft {
            let ratio = if ft > 0.0 { st / ft } else { f64::INFINITY };
            let dn = if let Some(band) = &self.crack_band {
                let kappa = band.tensile_ratio(ft, young, p.size);
                if kappa <= 1.0 || ratio >= kappa {
                    1.0
                } else {
                    linear_softening_damage(ratio, 0.0, kappa)
                }
            } else if ratio >= self.ultimate {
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
            let kappa = match &self.crack_band {
                Some(band) => band.shear_ratio(self.residual, young, *eps_c0, p.size),
                None => self.softening,
            };
            let dn = if kappa > 1.0 {
                linear_softening_damage(eps1 / *eps_c0, self.residual, kappa)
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
