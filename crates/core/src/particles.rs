//! The particle set: flat arrays (structure of arrays) of f64 state, spatially sorted.
//!
//! Each array holds one quantity for all particles, indexed by the *internal slot*. After
//! [`ParticleSet::spatial_sort`] the slots follow a Morton (Z-order) curve over a cell grid of
//! about one particle diameter, so particles that interact are close in memory. The original
//! particle id of slot `i` is `id[i]`; [`ParticleSet::slot_of`] maps back. Every output is
//! written in original-id order through [`ParticleSet::to_id_order`], so results do not depend
//! on the internal order.
//!
//! Rotational state (angular velocity, torque, moment of inertia) is allocated only when some
//! active effect needs rotation ([`ParticleSet::enable_rotation`]); otherwise those vectors stay
//! empty and cost nothing.
//!
//! Units: positions m, velocities m/s, forces N, torques N·m, radii m, masses kg, inertia kg·m².

use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Particle flag bits stored in [`ParticleSet::flags`].
pub mod flags {
    /// Particle velocity is prescribed (not integrated from forces).
    pub const FIXED: u8 = 1;
    /// Member of the low grip (direct tension), driven with the low grip velocity.
    pub const GRIP_LOW: u8 = 2;
    /// Member of the high grip (direct tension), driven with the high grip velocity.
    pub const GRIP_HIGH: u8 = 4;
    /// Boundary/ghost particle (boundary layers of a continuum method): not part of the specimen statistics.
    pub const BOUNDARY: u8 = 8;
}

/// All particles of a simulation, one flat array per quantity.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ParticleSet {
    /// Original particle id of each internal slot.
    pub id: Vec<u32>,
    /// Current centre position (m).
    pub pos: Vec<Vec3>,
    /// Reference (initial) position (m), for displacements.
    pub pos0: Vec<Vec3>,
    /// Velocity (m/s).
    pub vel: Vec<Vec3>,
    /// Force accumulated in the current step (N).
    pub force: Vec<Vec3>,
    /// Radius (m). For lattice particles: half the lattice spacing.
    pub radius: Vec<f64>,
    /// Mass (kg).
    pub mass: Vec<f64>,
    /// Flag bits, see [`flags`].
    pub flags: Vec<u8>,
    /// Angular velocity (rad/s); empty unless rotation is enabled.
    pub angvel: Vec<Vec3>,
    /// Torque accumulated in the current step (N·m); empty unless rotation is enabled.
    pub torque: Vec<Vec3>,
    /// Moment of inertia of a solid sphere, 2/5 m r² (kg·m²); empty unless rotation is enabled.
    pub inertia: Vec<f64>,
    slot: Vec<u32>,
}

impl ParticleSet {
    /// Builds a set of solid spheres of density `rho` (kg/m³); particle `i` gets id `i`.
    pub fn from_spheres(centers: &[Vec3], radii: &[f64], rho: f64) -> Self {
        assert_eq!(centers.len(), radii.len(), "one radius per centre");
        let n = centers.len();
        let mass: Vec<f64> = radii
            .iter()
            .map(|r| rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        ParticleSet {
            id: (0..n as u32).collect(),
            pos: centers.to_vec(),
            pos0: centers.to_vec(),
            vel: vec![Vec3::zeros(); n],
            force: vec![Vec3::zeros(); n],
            radius: radii.to_vec(),
            mass,
            flags: vec![0; n],
            angvel: Vec::new(),
            torque: Vec::new(),
            inertia: Vec::new(),
            slot: (0..n as u32).collect(),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when the set holds no particle.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// True when rotational state is allocated.
    pub fn has_rotation(&self) -> bool {
        !self.angvel.is_empty()
    }

    /// Allocates angular velocity, torque and sphere inertia (2/5 m r²). Idempotent.
    pub fn enable_rotation(&mut self) {
        if self.has_rotation() {
            return;
        }
        let n = self.len();
        self.angvel = vec![Vec3::zeros(); n];
        self.torque = vec![Vec3::zeros(); n];
        self.inertia = self
            .mass
            .iter()
            .zip(&self.radius)
            .map(|(m, r)| 0.4 * m * r * r)
            .collect();
    }

    /// Internal slot of the particle with original id `id`.
    pub fn slot_of(&self, id: u32) -> usize {
        self.slot[id as usize] as usize
    }

    /// Copies a per-slot array into original-id order (`out[id] = internal[slot_of(id)]`).
    pub fn to_id_order<T: Copy>(&self, internal: &[T], out: &mut Vec<T>) {
        out.clear();
        out.extend(self.slot.iter().map(|&s| internal[s as usize]));
    }

    /// Zeroes forces (and torques when rotation is on).
    pub fn clear_forces(&mut self) {
        self.force.iter_mut().for_each(|f| *f = Vec3::zeros());
        self.torque.iter_mut().for_each(|t| *t = Vec3::zeros());
    }

    /// Total kinetic energy, translational plus rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.vel[i].norm_squared();
        }
        for i in 0..self.angvel.len() {
            e += 0.5 * self.inertia[i] * self.angvel[i].norm_squared();
        }
        e
    }

    /// Total linear momentum (kg·m/s).
    pub fn momentum(&self) -> Vec3 {
        self.mass
            .iter()
            .zip(&self.vel)
            .fold(Vec3::zeros(), |acc, (m, v)| acc + *m * v)
    }

    /// Total angular momentum about the origin, orbital plus spin (kg·m²/s).
    pub fn angular_momentum(&self) -> Vec3 {
        let mut l = Vec3::zeros();
        for i in 0..self.len() {
            l += self.mass[i] * self.pos[i].cross(&self.vel[i]);
        }
        for i in 0..self.angvel.len() {
            l += self.inertia[i] * self.angvel[i];
        }
        l
    }

    /// Axis-aligned bounds of the particle surfaces (min over c−r, max over c+r).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for (p, r) in self.pos.iter().zip(&self.radius) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k] - r);
                hi[k] = hi[k].max(p[k] + r);
            }
        }
        (lo, hi)
    }

    /// Sorts the slots along a Morton curve of cells of size `cell` (m) and returns the
    /// permutation applied: `perm[new_slot] = old_slot`. Callers that keep their own
    /// per-particle arrays must permute them with [`permute`] and remap stored slot indices
    /// with the inverse.
    pub fn spatial_sort(&mut self, cell: f64) -> Vec<u32> {
        let n = self.len();
        if n == 0 {
            return Vec::new();
        }
        let (lo, _) = self.bounds();
        let mut keys: Vec<(u64, u32)> = (0..n)
            .map(|i| {
                let c = (self.pos[i] - lo) / cell;
                let q = |x: f64| (x.max(0.0) as u64).min((1 << 21) - 1);
                (morton3(q(c.x), q(c.y), q(c.z)), i as u32)
            })
            .collect();
        // Stable on ties through the slot index, so the order is fully deterministic.
        keys.sort_unstable();
        let perm: Vec<u32> = keys.iter().map(|k| k.1).collect();
        self.apply_permutation(&perm);
        perm
    }

    /// Reorders every array by `perm` (`new[k] = old[perm[k]]`) and updates the id map.
    pub fn apply_permutation(&mut self, perm: &[u32]) {
        permute(&mut self.id, perm);
        permute(&mut self.pos, perm);
        permute(&mut self.pos0, perm);
        permute(&mut self.vel, perm);
        permute(&mut self.force, perm);
        permute(&mut self.radius, perm);
        permute(&mut self.mass, perm);
        permute(&mut self.flags, perm);
        if self.has_rotation() {
            permute(&mut self.angvel, perm);
            permute(&mut self.torque, perm);
            permute(&mut self.inertia, perm);
        }
        for (s, &id) in self.id.iter().enumerate() {
            self.slot[id as usize] = s as u32;
        }
    }
}

/// Reorders `v` so that `v_new[k] = v_old[perm[k]]`.
pub fn permute<T: Copy>(v: &mut Vec<T>, perm: &[u32]) {
    if v.is_empty() {
        return;
    }
    let old = std::mem::take(v);
    v.extend(perm.iter().map(|&p| old[p as usize]));
}

/// Interleaves the low 21 bits of three integers into a 63-bit Morton code.
fn morton3(x: u64, y: u64, z: u64) -> u64 {
    fn spread(mut v: u64) -> u64 {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x1f00000000ffff;
        v = (v | v << 16) & 0x1f0000ff0000ff;
        v = (v | v << 8) & 0x100f00f00f00f00f;
        v = (v | v << 4) & 0x10c30c30c30c30c3;
        v = (v | v << 2) & 0x1249249249249249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton3(1, 0, 0), 1);
        assert_eq!(morton3(0, 1, 0), 2);
        assert_eq!(morton3(0, 0, 1), 4);
        assert_eq!(morton3(3, 0, 0), 9);
    }

    #[test]
    fn sort_keeps_id_map_consistent() {
        let centers: Vec<Vec3> = (0..50)
            .map(|i| {
                Vec3::new(
                    ((i * 37) % 50) as f64,
                    ((i * 11) % 7) as f64,
                    (i % 3) as f64,
                )
            })
            .collect();
        let radii = vec![0.4; 50];
        let mut p = ParticleSet::from_spheres(&centers, &radii, 1000.0);
        p.enable_rotation();
        p.spatial_sort(1.0);
        for id in 0..50u32 {
            let s = p.slot_of(id);
            assert_eq!(p.id[s], id);
            assert_eq!(p.pos[s], centers[id as usize]);
        }
        let mut out = Vec::new();
        p.to_id_order(&p.pos, &mut out);
        assert_eq!(out, centers);
        // Sorting changed the order (the input is scrambled along x).
        assert_ne!(p.id, (0..50).collect::<Vec<u32>>());
    }
}
