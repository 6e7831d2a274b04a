//! Boundary conditions shared by both solvers: rigid planar walls and gripped particle groups.
//!
//! The loading crate owns the *control* (wall velocities, servo, stress paths); each solver
//! owns the *contact* with the walls in the way its method needs (a sphere–plane spring, mirror
//! images, a penalty on the kernel support, ...) and reports the
//! force the particles exert on each wall. Walls are infinite planes normal to a coordinate
//! axis; a wall on the `Low` side pushes particles towards `+axis`, a `High` wall towards
//! `−axis`.

use crate::{ParticleSet, Vec3};
use serde::{Deserialize, Serialize};

/// Which face of the specimen a wall closes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    /// The face at the low coordinate (wall normal +axis).
    Low,
    /// The face at the high coordinate (wall normal −axis).
    High,
}

/// A rigid planar wall normal to axis `axis`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Axis of the wall normal (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// Which face.
    pub side: Side,
    /// Plane coordinate along `axis` (m).
    pub pos: f64,
    /// Velocity along `axis` (m/s, positive towards +axis).
    pub vel: f64,
    /// Coulomb friction coefficient of the particle–wall contact (0 = frictionless).
    pub friction: f64,
    /// Contacts with particles are computed only when true.
    pub active: bool,
    /// Force exerted by the particles on the wall in the last step (N), set by the solver.
    pub force: Vec3,
    /// Sum of the normal contact stiffnesses on the wall in the last step (N/m), set by the
    /// solver; the servo bounds its gain with it.
    pub stiffness: f64,
    /// Number of particles touching the wall in the last step, set by the solver.
    pub contacts: usize,
    /// Mean penetration of the particles into the wall in the last step (m), set by solvers
    /// whose wall contact is a numerical spring that is not part of the material (the
    /// stiffness-weighted mean overlap Σk·δ/Σk of sphere–plane springs); 0 where the wall
    /// treatment models material (a penalty standing for the half cell between the particle
    /// and the wall). The loading
    /// controller measures the specimen between its faces, `pos ∓ penetration`, so strains
    /// exclude the contact-spring compliance.
    #[serde(default)]
    pub penetration: f64,
}

impl Wall {
    /// A frictionless, active wall at rest.
    pub fn new(axis: usize, side: Side, pos: f64) -> Self {
        Wall {
            axis,
            side,
            pos,
            vel: 0.0,
            friction: 0.0,
            active: true,
            force: Vec3::zeros(),
            stiffness: 0.0,
            contacts: 0,
            penetration: 0.0,
        }
    }

    /// +1 for a low wall (normal +axis), −1 for a high wall.
    #[inline]
    pub fn sign(&self) -> f64 {
        match self.side {
            Side::Low => 1.0,
            Side::High => -1.0,
        }
    }

    /// Unit normal pointing into the specimen.
    pub fn normal(&self) -> Vec3 {
        let mut n = Vec3::zeros();
        n[self.axis] = self.sign();
        n
    }

    /// Overlap of a sphere of centre `x` and radius `r` with the wall (m, > 0 when touching).
    #[inline]
    pub fn overlap(&self, x: &Vec3, r: f64) -> f64 {
        r - self.sign() * (x[self.axis] - self.pos)
    }

    /// Compressive normal load on the wall (N, positive when the particles press on it).
    pub fn normal_load(&self) -> f64 {
        -self.sign() * self.force[self.axis]
    }

    /// Clears the per-step measurements before a solver accumulates them.
    pub fn clear_measurements(&mut self) {
        self.force = Vec3::zeros();
        self.stiffness = 0.0;
        self.contacts = 0;
        self.penetration = 0.0;
    }
}

/// A group of particles (selected by a flag bit) whose velocity is prescribed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grip {
    /// Flag bit selecting the members (see [`crate::particles::flags`]).
    pub flag: u8,
    /// Prescribed velocity of every member (m/s).
    pub vel: Vec3,
    /// Sum of the forces on the members from the rest of the specimen in the last step (N),
    /// set by the solver.
    pub force: Vec3,
    /// Displacement of the grip since the start (m), advanced by [`Boundary::advance`].
    pub displacement: Vec3,
}

/// All boundary conditions of a simulation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Rigid walls.
    pub walls: Vec<Wall>,
    /// Gripped particle groups.
    pub grips: Vec<Grip>,
}

impl Boundary {
    /// Clears per-step wall and grip measurements.
    pub fn clear_measurements(&mut self) {
        self.walls.iter_mut().for_each(Wall::clear_measurements);
        self.grips.iter_mut().for_each(|g| g.force = Vec3::zeros());
    }

    /// Moves walls and grips with their velocities over `dt`.
    pub fn advance(&mut self, dt: f64) {
        for w in &mut self.walls {
            w.pos += w.vel * dt;
        }
        for g in &mut self.grips {
            g.displacement += g.vel * dt;
        }
    }

    /// Gives every grip member its grip's prescribed velocity (and no spin when rotation is
    /// allocated); a particle in several grips takes the last one's. Runs after the first half
    /// kick, before the drift.
    pub fn impose_grips(&self, p: &mut ParticleSet) {
        let gmask = self.grips.iter().fold(0u8, |m, g| m | g.flag);
        if gmask == 0 {
            return;
        }
        let rot = p.has_rotation();
        for i in 0..p.len() {
            if p.flags[i] & gmask != 0 {
                for g in &self.grips {
                    if p.flags[i] & g.flag != 0 {
                        p.vel[i] = g.vel;
                    }
                }
                if rot {
                    p.angvel[i] = Vec3::zeros();
                }
            }
        }
    }

    /// Sets each grip's `force` to the sum of the forces on its members (ascending slot
    /// order, one pass over the particles): the load the specimen puts on the grip.
    pub fn measure_grips(&mut self, p: &ParticleSet) {
        if self.grips.is_empty() {
            return;
        }
        let gmask = self.grips.iter().fold(0u8, |m, g| m | g.flag);
        for g in self.grips.iter_mut() {
            g.force = Vec3::zeros();
        }
        for (i, &fl) in p.flags.iter().enumerate() {
            if fl & gmask != 0 {
                for g in self.grips.iter_mut() {
                    if fl & g.flag != 0 {
                        g.force += p.force[i];
                    }
                }
            }
        }
    }

    /// The wall on `axis`, `side`, if any.
    pub fn wall(&self, axis: usize, side: Side) -> Option<&Wall> {
        self.walls.iter().find(|w| w.axis == axis && w.side == side)
    }
}
