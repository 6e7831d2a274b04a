//! Strength criteria behind one trait, in the rock-mechanics convention (compression positive,
//! σ1 ≥ σ2 ≥ σ3; the solver converts its tension-positive stress with
//! [`saxum_core::stress::rock_principal`]).
//!
//! * **Mohr–Coulomb** with a tension cut-off: σ1 = σc + kσ3, k = (1 + sin φ)/(1 − sin φ),
//!   σc = 2c cos φ/(1 − sin φ); tension failure when σ3 ≤ −σt.
//! * **Linear unified strength theory** (Yu 1991; REFERENCE §4) with a tension cut-off σt.
//! * **Nonlinear unified (Hoek–Brown type)** (Yu, Zan, Zhao & Yoshimine 2002)
//!   **[reconstructed form]** with a tension cut-off σt.
//!
//! The formulas, with their equations and sources, are the method-agnostic ones of
//! [`saxum_core::strength`] (re-exported here); this module adds the tension cut-off, the
//! per-particle scaling and the construction from the scene config.
//!
//! Heterogeneity enters as a per-particle strength factor `scale` that multiplies σc (and
//! c, σt) — REFERENCE §3 Weibull draws.

use crate::config::CriterionConfig;
pub use saxum_core::strength::{
    k_of_friction, linear_unified_strength, nonlinear_unified_strength, unified_f, yu_piecewise,
};

/// A strength criterion on principal stresses (compression positive, σ1 ≥ σ2 ≥ σ3).
pub trait StrengthCriterion: Send + Sync {
    /// Name for reports.
    fn name(&self) -> &'static str;
    /// The major principal stress σ1 at failure for given σ2, σ3 (Pa), with the strength
    /// parameters multiplied by `scale`.
    fn strength(&self, s2: f64, s3: f64, scale: f64) -> f64;
    /// Tensile strength σt (Pa, positive), before scaling.
    fn tensile_strength(&self) -> f64;
    /// True when the compressive/shear branch is reached: σ1 ≥ strength(σ2, σ3).
    #[inline]
    fn shear_failure(&self, s: [f64; 3], scale: f64) -> bool {
        s[0] >= self.strength(s[1], s[2], scale)
    }
    /// True when the tension cut-off is reached: σ3 ≤ −σt·scale.
    #[inline]
    fn tensile_failure(&self, s: [f64; 3], scale: f64) -> bool {
        -s[2] >= self.tensile_strength() * scale
    }
}

/// Mohr–Coulomb with tension cut-off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MohrCoulomb {
    /// σc = 2c cos φ/(1 − sin φ) (Pa).
    pub sigma_c: f64,
    /// k = (1 + sin φ)/(1 − sin φ).
    pub k: f64,
    /// Tensile cut-off σt (Pa).
    pub tensile: f64,
}

impl MohrCoulomb {
    /// From cohesion c (Pa), friction angle φ (degrees) and cut-off σt (Pa).
    pub fn new(cohesion: f64, friction_deg: f64, tensile: f64) -> Self {
        let phi = friction_deg.to_radians();
        MohrCoulomb {
            sigma_c: 2.0 * cohesion * phi.cos() / (1.0 - phi.sin()),
            k: k_of_friction(friction_deg),
            tensile,
        }
    }
}

impl StrengthCriterion for MohrCoulomb {
    fn name(&self) -> &'static str {
        "MohrCoulomb"
    }
    #[inline]
    fn strength(&self, _s2: f64, s3: f64, scale: f64) -> f64 {
        self.sigma_c * scale + self.k * s3
    }
    fn tensile_strength(&self) -> f64 {
        self.tensile
    }
}

/// Linear unified strength criterion (Yu 1991).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearUnified {
    /// σc (Pa).
    pub sigma_c: f64,
    /// k = (1 + sin φ)/(1 − sin φ).
    pub k: f64,
    /// Weight b ∈ [0, 1] of σ2.
    pub b: f64,
    /// Tensile cut-off σt (Pa).
    pub tensile: f64,
}

impl StrengthCriterion for LinearUnified {
    fn name(&self) -> &'static str {
        "LinearUnified"
    }
    #[inline]
    fn strength(&self, s2: f64, s3: f64, scale: f64) -> f64 {
        linear_unified_strength(s2, s3, self.sigma_c * scale, self.k, self.b)
    }
    fn tensile_strength(&self) -> f64 {
        self.tensile
    }
}

/// Nonlinear (Hoek–Brown type) unified criterion [reconstructed form].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearUnified {
    /// σc (Pa).
    pub sigma_c: f64,
    /// Hoek–Brown m.
    pub m: f64,
    /// Hoek–Brown s.
    pub s: f64,
    /// Weight b ∈ [0, 1].
    pub b: f64,
    /// Tensile cut-off σt (Pa).
    pub tensile: f64,
}

impl StrengthCriterion for NonlinearUnified {
    fn name(&self) -> &'static str {
        "NonlinearUnified"
    }
    #[inline]
    fn strength(&self, s2: f64, s3: f64, scale: f64) -> f64 {
        nonlinear_unified_strength(s2, s3, self.sigma_c * scale, self.m, self.s, self.b)
    }
    fn tensile_strength(&self) -> f64 {
        self.tensile
    }
}

/// Builds the criterion of a scene.
pub fn from_config(c: &CriterionConfig) -> Box<dyn StrengthCriterion> {
    match *c {
        CriterionConfig::MohrCoulomb {
            cohesion,
            friction_deg,
            tensile_strength,
        } => Box::new(MohrCoulomb::new(cohesion, friction_deg, tensile_strength)),
        CriterionConfig::LinearUnified {
            sigma_c,
            friction_deg,
            b,
            tensile_strength,
        } => Box::new(LinearUnified {
            sigma_c,
            k: k_of_friction(friction_deg),
            b,
            tensile: tensile_strength,
        }),
        CriterionConfig::NonlinearUnified {
            sigma_c,
            m,
            s,
            b,
            tensile_strength,
        } => Box::new(NonlinearUnified {
            sigma_c,
            m,
            s,
            b,
            tensile: tensile_strength,
        }),
    }
}
