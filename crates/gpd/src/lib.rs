//! # saxum-gpd — General Particle Dynamics
//!
//! GPD (Zhou & Zhang 2017, Eng. Geol. 224:29–42, seed 000; Zhou, Bi & Qian 2015–2018; Ma, Wang
//! & Ren 2011) is an SPH solid with a strength criterion, elastic-brittle damage and
//! statistical heterogeneity. This crate implements it behind [`saxum_core::Solver`]:
//!
//! * [`kernel`] — cubic B-spline and Wendland C2 kernels, support 2h, h = h_over_dx·dx on a
//!   lattice; on a packing or an import h_i = h_over_dx·V_i^(1/3) per particle and
//!   h_ij = (h_i + h_j)/2 per pair (volumes: the specimen volume shared ∝ r³, `solver::setup`);
//! * [`state`] — per-particle material constants and state, the state that effects act on
//!   ([`GpdState`]);
//! * [`solver`] — continuity, momentum (σ/ρ² symmetric form), velocity gradient, Jaumann
//!   hypo-elasticity, walls, grips, cracks ([`GpdSolver`]);
//! * [`effects`] — artificial viscosity, artificial stress, kernel-gradient correction
//!   (pair-loop options), gravity and viscous damping (stage effects);
//! * [`criterion`] — Mohr–Coulomb, linear and nonlinear unified strength criteria (the
//!   formulas of [`saxum_core::strength`] with tension cut-off and per-particle scaling);
//! * [`damage`] — RFPA-type damage law with residual strength **\[reconstructed\]**.
//!
//! Internally stress is tension positive (σ = −pI + S); criteria work compression positive.
//!
//! ## Reconstructed choices (each a named option with its default)
//! | choice | option | default |
//! |---|---|---|
//! | nonlinear unified criterion form | `CriterionConfig::NonlinearUnified` | REFERENCE §4 form |
//! | RFPA damage: residual λ, η = εtu/εt0 | `DamageConfig::{residual, ultimate_tensile_ratio}` | 0.1, 5 |
//! | crack rule: both particles cracked (D ≥ crack_damage; with the crack-band law, the end of the softening), opening pairs drop out | `DamageConfig::crack_damage` | 0.95 |
//! | closed cracks carry pressure (unilateral) | `DamageConfig::unilateral` | true |
//! | post-peak branch: RFPA drop, or linear softening over κ = ε_r/ε0 from a fracture energy and the particle size (crack band) or one κ for all particles | `DamageConfig::softening` | `Drop` |
//! | Weibull scale = input value (RFPA) vs. mean = input | `WeibullConfig::normalize_mean` | false |
//! | kernel-gradient correction | effect `KernelCorrection`; `GpdConfig::auto_correction` | off unless listed on a lattice; on for packings and imports |
//! | momentum form: antisymmetric, or less its zeroth-order residual | `GpdConfig::momentum` (`MomentumForm`) | `Auto`: `Symmetric` on a lattice, `Consistent` on packings and imports |
//! | walls: mirror images (frictionless symmetry planes); or the half-cell penalty | `GpdBoundaryConfig::{Mirror, Penalty}` | `Mirror { factor: 1.0 }` |
//! | 2D plane strain for verification | `GpdConfig::dimension` | 3 |

pub mod config;
pub mod criterion;
pub mod damage;
pub mod effects;
pub mod kernel;
pub mod solver;
pub mod state;

pub use config::GpdConfig;
pub use solver::GpdSolver;
pub use state::GpdState;

/// Errors of solver construction.
#[derive(Debug, Clone, PartialEq)]
pub enum GpdError {
    /// An effect that does not apply to GPD (named).
    UnsupportedEffect(&'static str),
    /// The specimen has no particle.
    EmptySpecimen,
    /// An invalid parameter.
    Config(String),
}

impl std::fmt::Display for GpdError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GpdError::UnsupportedEffect(e) => {
                write!(f, "effect {e} does not apply to the gpd method")
            }
            GpdError::EmptySpecimen => f.write_str("the specimen has no particle"),
            GpdError::Config(m) => write!(f, "invalid gpd parameter: {m}"),
        }
    }
}

impl std::error::Error for GpdError {}
