//! Work done on the specimen by the walls and grips, integrated step by step, for the energy
//! balance of `curve.csv` (`work` column; the other terms come from [`crate::Energies`]).
//!
//! ## Rule
//! A wall moves along its axis only, so only the normal component of the force it exerts does
//! work. The wall's force on the particles is `−wall.force` (the solver measures the force the
//! particles exert on the wall), and over a step the wall moves by Δx = x_new − x_old (the
//! driver moves it before the solver measures the force at the new position). The work is
//! integrated by the trapezoidal rule on the measured forces:
//!
//! W += −½ (F_old + F_new)·Δx  per wall (normal component),
//!
//! exact for a linear spring, second order in dt. A grip prescribes the velocity of its
//! members; the agent that holds it applies −F_g (F_g: the force of the rest of the specimen
//! on the members, [`crate::Grip::force`]) plus the force that changes the members' momentum,
//! so W += −½ (F_g,old + F_g,new)·Δd + ½ M_g (|v_new|² − |v_old|²), with M_g the members' mass
//! (their kinetic energy is part of K).

use crate::{Boundary, ParticleSet, Vec3};
use serde::{Deserialize, Serialize};

/// Running work of the walls and grips (J) and the last measurements it integrates from.
/// Plain data, so that a checkpoint can store it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundaryWork {
    /// Work done on the specimen so far (J).
    pub work: f64,
    /// Per wall: position (m) and normal force component on the wall (N) of the last step.
    walls: Vec<(f64, f64)>,
    /// Per grip: displacement (m), force (N) and velocity (m/s) of the last step.
    grips: Vec<(Vec3, Vec3, Vec3)>,
    /// Mass of each grip's members (kg).
    grip_mass: Vec<f64>,
}

impl BoundaryWork {
    /// Starts the integration from the current boundary (zero work).
    pub fn new(boundary: &Boundary, particles: &ParticleSet) -> Self {
        let grip_mass = boundary
            .grips
            .iter()
            .map(|g| {
                particles
                    .flags
                    .iter()
                    .zip(&particles.mass)
                    .filter(|(f, _)| **f & g.flag != 0)
                    .map(|(_, m)| m)
                    .sum()
            })
            .collect();
        let mut w = BoundaryWork {
            work: 0.0,
            walls: Vec::new(),
            grips: Vec::new(),
            grip_mass,
        };
        w.remember(boundary);
        w
    }

    fn remember(&mut self, b: &Boundary) {
        self.walls.clear();
        self.walls
            .extend(b.walls.iter().map(|w| (w.pos, w.force[w.axis])));
        self.grips.clear();
        self.grips
            .extend(b.grips.iter().map(|g| (g.displacement, g.force, g.vel)));
    }

    /// Adds the work of the step just taken (after the solver measured the boundary).
    pub fn after_step(&mut self, b: &Boundary) {
        if self.walls.len() == b.walls.len() {
            for (w, &(x0, f0)) in b.walls.iter().zip(&self.walls) {
                self.work -= 0.5 * (f0 + w.force[w.axis]) * (w.pos - x0);
            }
        }
        if self.grips.len() == b.grips.len() {
            for ((g, &(d0, f0, v0)), &m) in b.grips.iter().zip(&self.grips).zip(&self.grip_mass) {
                self.work -= 0.5 * (f0 + g.force).dot(&(g.displacement - d0));
                self.work += 0.5 * m * (g.vel.norm_squared() - v0.norm_squared());
            }
        }
        self.remember(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Side, Wall};

    /// A wall pressing a linear spring F = k·δ from δ = 0 to δ = 1 mm in 100 steps: the
    /// trapezoidal work is ½kδ² exactly.
    #[test]
    fn work_on_a_linear_spring_is_exact() {
        let k = 1e9;
        let mut b = Boundary {
            walls: vec![Wall::new(1, Side::High, 1.0)],
            grips: Vec::new(),
        };
        let p = ParticleSet::default();
        let mut w = BoundaryWork::new(&b, &p);
        b.walls[0].vel = -1e-3 / 100.0;
        for _ in 0..100 {
            b.advance(1.0);
            let delta = 1.0 - b.walls[0].pos;
            // Particles push the high wall towards +y.
            b.walls[0].force = Vec3::new(0.0, k * delta, 0.0);
            w.after_step(&b);
        }
        let expect = 0.5 * k * 1e-6;
        assert!(
            (w.work - expect).abs() < 1e-9 * expect,
            "{} vs {expect}",
            w.work
        );
    }
}
