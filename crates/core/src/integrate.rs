//! Explicit time integration and critical time steps.
//!
//! Kick–drift–kick (velocity Verlet, equivalent to the leapfrog scheme used by Yade): with
//! a = F/m and α = T/I,
//!
//! ```text
//! v(t+dt/2) = v(t) + a(t)·dt/2            (kick)
//! x(t+dt)   = x(t) + v(t+dt/2)·dt         (drift)
//! a(t+dt)   = F(x(t+dt))/m                (force stage)
//! v(t+dt)   = v(t+dt/2) + a(t+dt)·dt/2    (kick)
//! ```
//!
//! It is symplectic and second order: the energy of an undamped elastic system oscillates
//! but does not drift. Spheres need no orientation for the bonded law (forces depend on the
//! relative angular velocity only), so rotation integrates ω alone: ω += T/I·dt/2 per kick.
//!
//! Particles flagged [`FIXED`](crate::particles::flags::FIXED) or as grip members keep their
//! prescribed velocity (set by the boundary) and are only drifted.
//!
//! Critical steps: the mass–spring limit `dt_c = sqrt(m/k)` (the exact limit is `2·sqrt(m/k)`
//! for one spring; a particle with several springs needs the margin) and the P-wave estimate
//! `dt = s·min R·sqrt(ρ/Y)` that Yade uses for spheres (Šmilauer et al., Yade documentation).

use crate::particles::{flags, ParticleSet};
use rayon::prelude::*;

const PRESCRIBED: u8 = flags::FIXED | flags::GRIP_LOW | flags::GRIP_HIGH;

/// Half (or full) kick: v += F/m·h and ω += T/I·h, skipping prescribed particles.
pub fn kick(p: &mut ParticleSet, h: f64) {
    let (force, mass, fl) = (&p.force, &p.mass, &p.flags);
    p.vel.par_iter_mut().enumerate().for_each(|(i, v)| {
        if fl[i] & PRESCRIBED == 0 {
            *v += force[i] * (h / mass[i]);
        }
    });
    if p.has_rotation() {
        let (torque, inertia) = (&p.torque, &p.inertia);
        p.angvel.par_iter_mut().enumerate().for_each(|(i, w)| {
            if fl[i] & PRESCRIBED == 0 {
                *w += torque[i] * (h / inertia[i]);
            }
        });
    }
}

/// Drift: x += v·dt for every particle.
pub fn drift(p: &mut ParticleSet, dt: f64) {
    let vel = &p.vel;
    p.pos
        .par_iter_mut()
        .zip(vel.par_iter())
        .for_each(|(x, v)| *x += v * dt);
}

/// Mass–spring critical step `min sqrt(m_i / k_i)` for per-particle summed stiffness `k_i`.
pub fn spring_critical_dt(mass: &[f64], stiffness_sum: &[f64]) -> f64 {
    mass.iter()
        .zip(stiffness_sum)
        .filter(|(_, k)| **k > 0.0)
        .map(|(m, k)| (m / k).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// Yade's P-wave time step for spheres: `s · min R · sqrt(ρ / Y)`.
pub fn pwave_dt(radius: &[f64], rho: f64, young: f64, safety: f64) -> f64 {
    let rmin = radius.iter().cloned().fold(f64::INFINITY, f64::min);
    safety * rmin * (rho / young).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    /// A chain of masses joined by linear springs (an elastic bar); undamped, the total energy
    /// must be conserved by the kick–drift–kick scheme.
    #[test]
    fn energy_conserved_on_elastic_chain() {
        let n = 40;
        let k = 1.0e6;
        let l0 = 0.01;
        let centers: Vec<Vec3> = (0..n).map(|i| Vec3::new(i as f64 * l0, 0.0, 0.0)).collect();
        let mut p = ParticleSet::from_spheres(&centers, &vec![0.005; n], 2500.0);
        // Initial velocity field: a smooth bump, zero net momentum.
        for i in 0..n {
            let s = (i as f64 / (n - 1) as f64 - 0.5) * std::f64::consts::PI;
            p.vel[i] = Vec3::new(0.3 * s.sin(), 0.0, 0.0);
        }
        let forces = |p: &mut ParticleSet| -> f64 {
            p.clear_forces();
            let mut e = 0.0;
            for i in 0..n - 1 {
                let d = p.pos[i + 1] - p.pos[i];
                let stretch = d.norm() - l0;
                let f = d.normalize() * (k * stretch);
                p.force[i] += f;
                p.force[i + 1] -= f;
                e += 0.5 * k * stretch * stretch;
            }
            e
        };
        let m = p.mass[0];
        let dt = 0.1 * spring_critical_dt(&[m], &[2.0 * k]);
        let mut u = forces(&mut p);
        let e0 = p.kinetic_energy() + u;
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            kick(&mut p, 0.5 * dt);
            drift(&mut p, dt);
            u = forces(&mut p);
            kick(&mut p, 0.5 * dt);
            let e = p.kinetic_energy() + u;
            worst = worst.max(((e - e0) / e0).abs());
        }
        assert!(worst < 1e-3, "relative energy error {worst}");
        assert!(p.momentum().norm() < 1e-12);
    }

    #[test]
    fn rotation_kick_uses_inertia() {
        let mut p = ParticleSet::from_spheres(&[Vec3::zeros()], &[0.1], 1000.0);
        p.enable_rotation();
        p.torque[0] = Vec3::new(0.0, 0.0, 2.0);
        kick(&mut p, 0.5);
        assert!((p.angvel[0].z - 1.0 / p.inertia[0]).abs() < 1e-12);
    }

    #[test]
    fn pwave_estimate() {
        let dt = pwave_dt(&[0.02, 0.04], 3000.0, 16e9, 0.5);
        assert!((dt - 0.5 * 0.02 * (3000.0f64 / 16e9).sqrt()).abs() < 1e-18);
    }
}
