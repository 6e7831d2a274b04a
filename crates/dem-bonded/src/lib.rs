//! # saxum-dem: bonded-particle DEM (Scholtès & Donzé 2013 / Yade JCFpm)
//!
//! Rigid, polydisperse spheres joined at setup by elastic-brittle bonds (seed 001,
//! Dinç Göğüş & Avşar 2022, eqs 1–5; Scholtès & Donzé 2013, J. Mech. Phys. Solids 61:352;
//! REFERENCE §1):
//!
//! * bonds between every pair with `D_eq ≤ γ_int·(R_x + R_y)` (eq. 1), γ_int given or solved
//!   for a mean coordination N ([`setup`]);
//! * normal force `F_n = k_n·u_n`, `k_n = 2Y·R_xR_y/(R_x + R_y)` (eqs 2–3), tensile limit
//!   `t·A_int`, `A_int = π·min(R_x, R_y)²` → mode I crack;
//! * incremental shear force `F_s ← rot(F_s) + k_s·Δu_s`, `k_s = P·k_n` (eq. 4), Mohr–Coulomb
//!   limit `c·A_int + F_n·tan φ` (eq. 5) → mode II crack ([`law`]);
//! * after a break the interaction is erased as in Yade (a bond broken in shear in
//!   compression keeps its reference and friction until its spheres move apart); contacts are
//!   frictional and compression-only with φ_res, created at zero force on touching;
//! * rigid frictionless (or Coulomb) walls and velocity grips of the shared
//!   [`Boundary`](saxum_core::Boundary); its own effects rotation and Cundall local
//!   damping ([`effects`]), and every body effect of [`saxum_core::effects`];
//! * its scene parameters ([`config`]), the `Dem((...))` method of a scene;
//! * kick–drift–kick integration ([`saxum_core::integrate`]), Yade's P-wave time step.
//!
//! Forces are computed per interaction in parallel and gathered per particle through its
//! interaction lists ([`incidence`]), each particle's sum in a fixed order, so results are
//! bit-for-bit independent of the rayon thread count ([`solver`]).

pub mod bonds;
pub mod config;
pub mod effects;
pub mod error;
pub mod incidence;
pub mod law;
pub mod setup;
pub mod solver;

pub use config::{DemConfig, Interaction, ShearIncrement};
pub use effects::DemState;
pub use error::DemError;
pub use law::{Eval, Inter, Law, Par};
pub use solver::DemSolver;

/// Vector components as one flat slice (for the per-component vector loops).
pub(crate) fn flat(v: &[saxum_core::Vec3]) -> &[f64] {
    bytemuck::cast_slice(v)
}

/// Vector components as one flat mutable slice.
pub(crate) fn flat_mut(v: &mut [saxum_core::Vec3]) -> &mut [f64] {
    bytemuck::cast_slice_mut(v)
}

/// Half kick on flat components, `y += x·(h·w)` (`w` = 1/m or 1/I per component); one
/// sequential vector loop, the body of every kick pass.
#[inline(always)]
pub(crate) fn kick_seq(y: &mut [f64], x: &[f64], w: &[f64], h: f64) {
    for ((y, x), w) in y.iter_mut().zip(x).zip(w) {
        *y += x * (h * w);
    }
}

/// Drift on flat components, `x += v·dt`; the body of every drift pass.
#[inline(always)]
pub(crate) fn drift_seq(x: &mut [f64], v: &[f64], dt: f64) {
    for (x, v) in x.iter_mut().zip(v) {
        *x += v * dt;
    }
}
