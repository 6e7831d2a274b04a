//! Run-time guards: checks of the state that stop a run which has failed numerically, before
//! its outputs look like results.
//!
//! ## Checks, in order (the first that fails is reported)
//! 1. **Non-finite particle state**: a position, velocity or spin component that is NaN or
//!    ±inf.
//! 2. **A particle far out of the specimen**: a centre farther than `bounds_factor × L`
//!    (default 10 L) outside the initial bounding box of the specimen (per axis), L its
//!    largest edge. A sphere freed at failure can fly off at metres per second (one of the
//!    500-sphere test specimen, 0.1 × 0.2 × 0.1 m, is 0.2 m out by ε1 = 0.6 %), so the
//!    margin is wide; a particle beyond it has been thrown out by an instability.
//! 3. **Non-finite energies** (kinetic, strain, dissipated, work).
//! 4. **Runaway energy**: energy appears that nothing supplied,
//!
//!    K + U > kinetic_factor × (|W_platens| + |W_body| + K_0 + U_0) + energy_floor,
//!
//!    with K, U the kinetic and strain energy, W the work of the walls, grips and body forces
//!    so far, K_0 + U_0 the energy at the start. Energy conservation gives
//!    K + U = W + K_0 + U_0 − D ≤ W + K_0 + U_0 (D ≥ 0 dissipated), so a factor of 100 leaves
//!    room for integration and contact-law errors of any real run and catches the energy an
//!    unstable integration creates (a viscous damping ratio with c·dt > 2, a blow-up).
//!    `energy_floor` (J) keeps round-off at zero work from tripping it.
//!
//! When several particles fail, the one with the smallest original id is reported, so the
//! report does not depend on the thread count. The checks are one parallel pass over the
//! particles (positions, velocities, spins) plus the energies the caller passes.

use crate::{Energies, ParticleSet, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Limits of the guard.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuardLimits {
    /// Runaway factor on the supplied energy (default 100).
    pub kinetic_factor: f64,
    /// Absolute allowance (J) of the runaway check (default 1e-6 J).
    pub energy_floor: f64,
    /// Distance outside the initial bounding box, in units of its largest edge (default 10).
    pub bounds_factor: f64,
}

impl Default for GuardLimits {
    fn default() -> Self {
        GuardLimits {
            kinetic_factor: 100.0,
            energy_floor: 1e-6,
            bounds_factor: 10.0,
        }
    }
}

/// Why a guard stopped a run: the step, the particle (original id) where one is at fault, the
/// quantity and its value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trip {
    /// Step at which the check failed.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Original id of the particle at fault, if the failure is a particle's.
    pub particle: Option<u32>,
    /// The quantity that failed (`position`, `velocity`, `spin`, `distance outside the
    /// specimen`, `kinetic energy`, ...).
    pub quantity: String,
    /// Its value (NaN or inf for a non-finite check; m or J otherwise).
    pub value: f64,
    /// The limit it exceeded (m or J); None for a non-finite value.
    pub limit: Option<f64>,
    /// One line for a person: `step 1234: particle 57 velocity is NaN`.
    pub message: String,
}

/// The guard of one run: the initial bounding box and energy it measures against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Guard {
    /// The limits.
    pub limits: GuardLimits,
    lo: Vec3,
    hi: Vec3,
    margin: f64,
    e0: f64,
}

/// What is wrong with one particle.
enum Fault {
    NonFinite(&'static str, f64),
    Outside(f64),
}

fn first_non_finite(v: &Vec3) -> Option<f64> {
    v.iter().copied().find(|x| !x.is_finite())
}

impl Guard {
    /// A guard for a specimen of bounding box `lo`–`hi` whose initial energies are `e0`.
    pub fn new(limits: GuardLimits, lo: Vec3, hi: Vec3, e0: &Energies) -> Guard {
        let edge = (hi - lo).amax();
        Guard {
            limits,
            lo,
            hi,
            margin: limits.bounds_factor * if edge.is_finite() { edge } else { 0.0 },
            e0: e0.kinetic + e0.strain,
        }
    }

    /// Kinetic plus strain energy at the start, K_0 + U_0 (J).
    pub fn initial_energy(&self) -> f64 {
        self.e0
    }

    fn fault(&self, p: &ParticleSet, i: usize) -> Option<Fault> {
        if let Some(x) = first_non_finite(&p.pos[i]) {
            return Some(Fault::NonFinite("position", x));
        }
        if let Some(x) = first_non_finite(&p.vel[i]) {
            return Some(Fault::NonFinite("velocity", x));
        }
        if p.has_rotation() {
            if let Some(x) = first_non_finite(&p.angvel[i]) {
                return Some(Fault::NonFinite("spin", x));
            }
        }
        let x = p.pos[i];
        let out = (0..3)
            .map(|k| (self.lo[k] - x[k]).max(x[k] - self.hi[k]))
            .fold(0.0, f64::max);
        (out > self.margin).then_some(Fault::Outside(out))
    }

    /// Checks the state after step `step` at time `time`: particles `p`, energies `e` and the
    /// work of the walls and grips `work` (J). None when every check passes.
    pub fn check(
        &self,
        step: u64,
        time: f64,
        p: &ParticleSet,
        e: &Energies,
        work: f64,
    ) -> Option<Trip> {
        let worst = (0..p.len())
            .into_par_iter()
            .filter_map(|i| self.fault(p, i).map(|f| (p.id[i], f)))
            .min_by_key(|(id, _)| *id);
        let trip = |particle, quantity: &str, value, limit, message: String| Trip {
            step,
            time,
            particle,
            quantity: quantity.to_string(),
            value,
            limit,
            message: format!("step {step}: {message}"),
        };
        if let Some((id, f)) = worst {
            return Some(match f {
                Fault::NonFinite(q, x) => {
                    trip(Some(id), q, x, None, format!("particle {id} {q} is {x}"))
                }
                Fault::Outside(d) => trip(
                    Some(id),
                    "distance outside the specimen",
                    d,
                    Some(self.margin),
                    format!(
                        "particle {id} is {d:.4e} m outside the initial bounding box of the \
                         specimen (limit {:.4e} m)",
                        self.margin
                    ),
                ),
            });
        }
        let named = [
            ("kinetic energy", e.kinetic),
            ("strain energy", e.strain),
            ("dissipated energy", e.dissipated()),
            ("body-force work", e.body_work),
            ("platen work", work),
        ];
        if let Some((q, x)) = named.iter().find(|(_, x)| !x.is_finite()) {
            return Some(trip(None, q, *x, None, format!("{q} is {x}")));
        }
        let supplied = work.abs() + e.body_work.abs() + self.e0;
        let limit = self.limits.kinetic_factor * supplied + self.limits.energy_floor;
        let stored = e.kinetic + e.strain;
        if stored > limit {
            return Some(trip(
                None,
                "kinetic energy",
                stored,
                Some(limit),
                format!(
                    "kinetic + strain energy {stored:.4e} J (kinetic {:.4e} J) exceeds {} × the \
                     supplied energy {supplied:.4e} J (platen and body-force work, initial \
                     energy) + {:.1e} J: energy created by an unstable integration",
                    e.kinetic, self.limits.kinetic_factor, self.limits.energy_floor
                ),
            ));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(n: usize) -> ParticleSet {
        let mut c = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    c.push(Vec3::new(i as f64, j as f64, k as f64) * 0.01 + Vec3::repeat(0.005));
                }
            }
        }
        let r = vec![0.005; c.len()];
        ParticleSet::from_spheres(&c, &r, 2700.0)
    }

    fn guard(p: &ParticleSet) -> Guard {
        let (lo, hi) = p.bounds();
        let limits = GuardLimits {
            bounds_factor: 1.0,
            ..Default::default()
        };
        Guard::new(limits, lo, hi, &Energies::default())
    }

    #[test]
    fn a_good_state_passes() {
        let p = cube(6);
        let g = guard(&p);
        let e = Energies {
            kinetic: 0.5,
            strain: 1.5,
            damped: 1.0,
            ..Default::default()
        };
        assert_eq!(g.check(10, 1e-3, &p, &e, 3.0), None);
    }

    #[test]
    fn nan_velocity_names_step_particle_and_quantity() {
        let mut p = cube(6);
        p.spatial_sort(0.01);
        let g = guard(&p);
        // Two faults: the smallest original id is reported whatever the slot order.
        let (s57, s90) = (p.slot_of(57), p.slot_of(90));
        p.vel[s57].y = f64::NAN;
        p.pos[s90].x = f64::INFINITY;
        let t = g
            .check(1234, 0.1, &p, &Energies::default(), 0.0)
            .expect("a NaN velocity must trip");
        assert_eq!(t.particle, Some(57));
        assert_eq!(t.quantity, "velocity");
        assert_eq!(t.message, "step 1234: particle 57 velocity is NaN");
    }

    #[test]
    fn a_particle_far_outside_trips_a_near_one_does_not() {
        let mut p = cube(5);
        let g = guard(&p);
        let s = p.slot_of(3);
        // Box [0, 0.05] m (surfaces), margin 0.05 m; the particle's centre is at z = 0.035 m.
        p.pos[s].z += 0.04; // 0.025 m outside: within the margin
        assert_eq!(g.check(1, 0.0, &p, &Energies::default(), 0.0), None);
        p.pos[s].z += 0.03; // 0.055 m outside
        let t = g.check(1, 0.0, &p, &Energies::default(), 0.0).unwrap();
        assert_eq!(t.particle, Some(3));
        assert_eq!(t.quantity, "distance outside the specimen");
        assert!((t.value - 0.055).abs() < 1e-12, "{}", t.value);
        assert!((t.limit.unwrap() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn runaway_energy_trips_against_the_supplied_work() {
        let p = cube(4);
        let g = guard(&p);
        let mut e = Energies {
            kinetic: 8e8,
            strain: 1e3,
            ..Default::default()
        };
        let t = g.check(11, 1e-5, &p, &e, 3.2).unwrap();
        assert_eq!(t.quantity, "kinetic energy");
        assert_eq!(t.particle, None);
        assert!(
            t.message.starts_with("step 11: kinetic + strain energy"),
            "{}",
            t.message
        );
        // The same energy supplied by the platens is a result, not a blow-up.
        assert_eq!(g.check(11, 1e-5, &p, &e, 8e8), None);
        // Body-force work counts as supplied.
        e.body_work = 8e8;
        assert_eq!(g.check(11, 1e-5, &p, &e, 0.0), None);
        e.strain = f64::NAN;
        assert_eq!(
            g.check(11, 1e-5, &p, &e, 0.0).unwrap().quantity,
            "strain energy"
        );
    }
}
