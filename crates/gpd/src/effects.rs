//! GPD effects.
//!
//! Two kinds, both chosen by the scene's effect list:
//! * **pair options** built into the SPH pair loops as compile-time switches (monomorphic
//!   variants of the loops; a scene that leaves one out runs a loop without it and allocates
//!   none of its arrays):
//!   - `ArtificialViscosity { alpha, beta }` — Monaghan: Π_ij = (−α c̄ μ_ij + β μ_ij²)/ρ̄_ij
//!     when v_ij·x_ij < 0, μ_ij = h v_ij·x_ij/(r_ij² + 0.01h²), c̄ the mean P-wave speed
//!     c_p = sqrt((K + 4G/3)/ρ) of the pair (Monaghan 1992; REFERENCE §3);
//!   - `ArtificialStress { epsilon, n }` — Monaghan 2000 / Gray, Monaghan & Swift 2001:
//!     R̄_k = −ε σ̄_k/ρ² for σ̄_k > 0 in the principal axes of σ, rotated back;
//!     the pair term f_ijⁿ(R_i + R_j), f_ij = W(r_ij)/W(dx); switched off across cracks;
//!   - `KernelCorrection` — Randles–Libersky / Bonet–Lok normalisation
//!     B_i = (Σ_j V_j (x_j − x_i) ⊗ ∇_iW_ij)^(−T), ∇̃W = B_i∇W in the velocity gradient and
//!     continuity, the work-conjugate σ_iB_i + σ_jB_j in the momentum equation (antisymmetric,
//!     so linear momentum is conserved) **[reconstructed: not confirmed as part of GPD]**.
//! * **stage effects** implementing [`saxum_core::Effect`] on [`GpdState`]:
//!   [`Gravity`] (Force stage: F += m g) and [`ViscousDamping`] (PostForce stage:
//!   F −= c m v, c = 2·ratio·ω_ref with ω_ref = π sqrt(E/ρ)/L_max, the first longitudinal mode of
//!   a free bar as long as the largest specimen extent).

use crate::state::GpdState;
use saxum_core::{Effect, Stage, StageMask, Vec3};

/// Pair-loop options chosen from the scene's effects.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairOptions {
    /// Artificial viscosity (α, β).
    pub viscosity: Option<(f64, f64)>,
    /// Artificial stress (ε, n).
    pub art_stress: Option<(f64, f64)>,
    /// Kernel-gradient correction.
    pub correction: bool,
}

/// Uniform body force per unit mass.
#[derive(Debug, Clone, Copy)]
pub struct Gravity {
    /// Acceleration (m/s²).
    pub g: Vec3,
}

impl Effect<GpdState> for Gravity {
    fn name(&self) -> &'static str {
        "Gravity"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::Force)
    }
    fn apply(&mut self, _stage: Stage, s: &mut GpdState, _dt: f64) {
        let g = self.g;
        let p = &mut s.particles;
        for i in 0..p.len() {
            let m = p.mass[i];
            p.force[i] += g * m;
        }
    }
}

/// Mass-proportional viscous damping F ← F − c m v.
#[derive(Debug, Clone, Copy)]
pub struct ViscousDamping {
    /// Fraction of critical damping of the reference mode.
    pub ratio: f64,
}

impl Effect<GpdState> for ViscousDamping {
    fn name(&self) -> &'static str {
        "ViscousDamping"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::PostForce)
    }
    fn apply(&mut self, _stage: Stage, s: &mut GpdState, dt: f64) {
        let c = 2.0 * self.ratio * s.omega_ref;
        let p = &mut s.particles;
        let mut e = 0.0;
        for i in 0..p.len() {
            let f = p.vel[i] * (c * p.mass[i]);
            e += f.dot(&p.vel[i]) * dt;
            p.force[i] -= f;
        }
        s.damped += e;
    }
}
