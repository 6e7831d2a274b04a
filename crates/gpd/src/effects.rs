//! GPD's own effects, and the effect list of a GPD scene.
//!
//! GPD's own effects are **pair terms** compiled into the SPH pair loops (monomorphic variants
//! of the loops; a scene that leaves one out runs a loop without it and allocates none of its
//! arrays):
//! - [`ArtificialViscosity`] — Monaghan: Π_ij = (−α c̄ μ_ij + β μ_ij²)/ρ̄_ij when
//!   v_ij·x_ij < 0, μ_ij = h v_ij·x_ij/(r_ij² + 0.01h²), c̄ the mean P-wave speed
//!   c_p = sqrt((K + 4G/3)/ρ) of the pair (Monaghan 1992; REFERENCE §3); a term of the
//!   momentum pass (and of the wall-image forces);
//! - [`ArtificialStress`] — Monaghan 2000 / Gray, Monaghan & Swift 2001: R̄_k = −ε σ̄_k/ρ² for
//!   σ̄_k > 0 in the principal axes of σ, rotated back; the pair term f_ijⁿ(R_i + R_j),
//!   f_ij = W(r_ij)/W(dx), of the momentum pass; switched off across cracks;
//! - [`KernelCorrection`] — Randles–Libersky / Bonet–Lok normalisation
//!   B_i = (Σ_j V_j (x_j − x_i) ⊗ ∇_iW_ij)^(−T), ∇̃W = B_i∇W in the velocity gradient and
//!   continuity (material pass), the work-conjugate σ_iB_i + σ_jB_j in the momentum equation
//!   (antisymmetric, so linear momentum is conserved) **[reconstructed: not confirmed as part
//!   of GPD]**.
//!
//! The body effects written once for every method ([`saxum_core::effects`]: gravity, viscous
//! damping, ...) run on [`GpdState`] through [`BodyState`], in their stages. [`accepts`] and
//! [`build`] are the registration: GPD runs the types listed in `own` and every body effect.

use crate::state::GpdState;
use crate::GpdError;
use saxum_core::effect::{build_list, ListError, Owned, Placement};
use saxum_core::scene::Validator;
use saxum_core::{ActiveEffect, BodyState, EffectKind, EffectParams, EffectSet, ParticleSet};
use serde::{Deserialize, Serialize};
use std::any::Any;

/// `ArtificialViscosity(alpha: 1.0, beta: 1.0)`: Monaghan's artificial viscosity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialViscosity {
    /// Linear coefficient α (≥ 0).
    pub alpha: f64,
    /// Quadratic coefficient β (≥ 0).
    pub beta: f64,
}

/// `ArtificialStress(epsilon: 0.3, n: 4.0)`: Monaghan–Gray artificial stress against the
/// tensile instability.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialStress {
    /// ε (0.3 in Gray et al. 2001), ≥ 0.
    pub epsilon: f64,
    /// Exponent n (4), > 0.
    pub n: f64,
}

/// `KernelCorrection`: Randles–Libersky kernel-gradient correction \[reconstructed\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct KernelCorrection;

impl EffectParams for ArtificialViscosity {
    fn name(&self) -> &'static str {
        "ArtificialViscosity"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        v.non_negative(&format!("{path}.alpha"), self.alpha);
        v.non_negative(&format!("{path}.beta"), self.beta);
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Method(self)
    }
}

impl EffectParams for ArtificialStress {
    fn name(&self) -> &'static str {
        "ArtificialStress"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        v.non_negative(&format!("{path}.epsilon"), self.epsilon);
        v.positive(&format!("{path}.n"), self.n);
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Method(self)
    }
}

impl EffectParams for KernelCorrection {
    fn name(&self) -> &'static str {
        "KernelCorrection"
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Method(self)
    }
}

/// The pair terms chosen from the scene's effects, compiled into the pair loops.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairOptions {
    /// Artificial viscosity (α, β).
    pub viscosity: Option<(f64, f64)>,
    /// Artificial stress (ε, n).
    pub art_stress: Option<(f64, f64)>,
    /// Kernel-gradient correction.
    pub correction: bool,
}

impl BodyState for GpdState {
    fn particles_mut(&mut self) -> &mut ParticleSet {
        &mut self.particles
    }
    fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    fn omega_ref(&self) -> f64 {
        self.omega_ref
    }
    /// The reference density ρ0 (uniform): a particle's volume is m/ρ0 = dx^d.
    fn density(&self) -> f64 {
        self.props.first().map_or(0.0, |p| p.rho0)
    }
    fn add_damped(&mut self, energy: f64) {
        self.damped += energy;
    }
    fn add_body_work(&mut self, energy: f64) {
        self.body_work += energy;
    }
}

/// GPD's own effects (the types this method registers), as pair-option edits.
fn own(params: &dyn Any, o: &mut PairOptions) -> Option<&'static str> {
    if let Some(a) = params.downcast_ref::<ArtificialViscosity>() {
        o.viscosity = Some((a.alpha, a.beta));
        Some("momentum and wall-image passes")
    } else if let Some(a) = params.downcast_ref::<ArtificialStress>() {
        o.art_stress = Some((a.epsilon, a.n));
        Some("momentum pass")
    } else if params.is::<KernelCorrection>() {
        o.correction = true;
        Some("correction, material and momentum passes")
    } else {
        None
    }
}

/// True when GPD runs this effect: one of its own types or a body effect.
pub fn accepts(e: &dyn EffectParams) -> bool {
    match e.kind() {
        EffectKind::Body(_) => true,
        EffectKind::Method(any) => own(any, &mut PairOptions::default()).is_some(),
    }
}

/// The effects of a GPD scene, built once at setup.
pub struct Built {
    /// The body effects, run through the stage lists.
    pub set: EffectSet<GpdState>,
    /// The pair terms.
    pub pair: PairOptions,
    /// Every active effect with where it runs, in scene order.
    pub active: Vec<ActiveEffect>,
}

/// Builds the effects of a scene list (scene order).
pub fn build(list: &[&dyn EffectParams]) -> Result<Built, GpdError> {
    let mut pair = PairOptions::default();
    let (set, active) = build_list::<GpdState>(list, |any| {
        own(any, &mut pair).map(|passes| Owned::Kept(Placement::PairTerm(passes)))
    })
    .map_err(|e| match e {
        ListError::Duplicate(n) => GpdError::Config(format!("effect {n} is listed twice")),
        ListError::Invalid(f, m) => GpdError::Config(format!("{f}: {m}")),
        ListError::Unsupported(n) => GpdError::UnsupportedEffect(n),
    })?;
    Ok(Built { set, pair, active })
}
