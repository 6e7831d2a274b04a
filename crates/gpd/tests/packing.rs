//! GPD on irregular particle sets (compacted random packings from the project's packer):
//! volumes shared in proportion to r³, per-particle smoothing lengths, symmetric h_ij and the
//! automatic kernel correction (`saxum_gpd::solver` setup). Verification: a linear velocity
//! field gives a uniform strain rate, the P-wave speed, and the homogeneous cube's peaks
//! against its strength criterion.
mod common;
use common::*;
use saxum_core::effect::{entry as ef, Entry, NONE};
use saxum_core::{Boundary, Mat3, Solver, Vec3};
use saxum_gpd::GpdSolver;
use std::f64::consts::PI;

/// One step of a linear velocity field v = A·x on a free specimen: the stress after the step
/// is the elastic response to the strain ε = sym(A)·dt, the same in every particle when the
/// velocity gradient is exact. Returns the largest deviation over |σ_exact| and the particle
/// count.
fn linear_field_error(spec: &saxum_core::specimen::Specimen, auto: bool) -> f64 {
    let (young, nu) = (10e9, 0.25);
    let mut cfg = elastic(young, nu);
    cfg.auto_correction = auto;
    let mut s = GpdSolver::new(spec, 2500.0, &cfg, NONE, 1).unwrap();
    let a = Mat3::new(1.0, 0.3, -0.2, 0.1, -0.5, 0.4, 0.25, -0.15, 0.7);
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            p.vel[i] = a * p.pos[i];
        }
    }
    let dt = 1e-3 * s.stable_dt();
    let mut b = Boundary::default();
    s.step(dt, &mut b);
    let eps = 0.5 * (a + a.transpose()) * dt;
    let k = young / (3.0 * (1.0 - 2.0 * nu));
    let g = young / (2.0 * (1.0 + nu));
    let tr = eps.trace();
    let want = (eps - Mat3::identity() * (tr / 3.0)) * (2.0 * g) + Mat3::identity() * (k * tr);
    let mut st = Vec::new();
    s.stress(&mut st);
    st.iter()
        .map(|x| (x - want).norm() / want.norm())
        .fold(0.0, f64::max)
}

/// A linear velocity field on an 8,000-sphere packing (radius ratio 1.5): with the automatic
/// kernel correction every particle, surface ones included, gets the exact strain rate (to
/// 1e-6 of the stress); without it the error is of order one at the surface.
#[test]
fn linear_field_gives_uniform_strain_on_a_packing() {
    let spec = packing([0.1, 0.1, 0.1], 8000, 1.5, 11);
    let with = linear_field_error(&spec, true);
    let without = linear_field_error(&spec, false);
    println!(
        "8000-sphere packing, linear field: max stress error {with:.3e} with the automatic \
         kernel correction, {without:.3e} without"
    );
    assert!(with < 1e-6, "{with}");
    assert!(without > 1e-2, "{without}");
}
