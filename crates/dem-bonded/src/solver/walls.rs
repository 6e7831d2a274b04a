//! Walls: sphere–plane contacts.
//!
//! The normal stiffness of a sphere–wall contact is Yade's for box and wall contacts
//! (`Ig2_Box_Sphere_ScGeom` and `Ig2_Wall_Sphere_ScGeom` give both radii of the geometry as the
//! sphere radius R, so eq. 3 with a platen of the rock's modulus gives `k_n = Y·R`).
//! Normal force `k_n·δ` with the overlap δ; frictionless unless `wall.friction > 0`, then an
//! incremental tangential force (`k_s = P·k_n`) with Coulomb slip `|F_s| ≤ μ·F_n`, kept per
//! particle–wall pair and dropped when the contact opens. The lever arm is `R − δ/2` (midpoint
//! of the overlap, as for sphere pairs). Wall contacts are evaluated in a sequential loop
//! (walls outer, particles inner, ascending) so the wall measurements have a fixed summation
//! order. Only candidate particles are visited: those within 1.5 Verlet skins of the wall
//! plane, listed whenever the neighbour list is rebuilt, the wall set changes or a wall has
//! moved more than half a skin since the listing (a particle moves at most one skin and the
//! wall half a skin before the list is renewed, so no touching particle is missed). A
//! particle that leaves the list has its wall shear force reset, as for an opened contact.

use super::DemSolver;
use saxum_core::{Boundary, Vec3};

impl DemSolver {
    /// The contacts of the candidate particles with the active walls (see the module docs):
    /// forces and torques added to the particles, the force, stiffness, contact count and
    /// penetration of each wall measured into `boundary`, the wall strain energy kept.
    pub(super) fn walls<const ROT: bool>(&mut self, boundary: &mut Boundary, dt: f64) {
        let p = &mut self.state.particles;
        let n = p.len();
        let law = self.law;
        if self.wall_fs.len() < boundary.walls.len() {
            self.wall_fs.resize(boundary.walls.len(), Vec::new());
        }
        let mut energy = 0.0;
        let cands = &self.wall_cand;
        for (wi, w) in boundary.walls.iter_mut().enumerate() {
            if !w.active {
                continue;
            }
            let nw = w.normal();
            let fric = w.friction > 0.0;
            let fsv = &mut self.wall_fs[wi];
            if fric && fsv.len() != n {
                fsv.clear();
                fsv.resize(n, Vec3::zeros());
            }
            let (mut wf, mut wk, mut wc, mut wkd) = (Vec3::zeros(), 0.0, 0usize, 0.0);
            for &i in &cands[wi] {
                let i = i as usize;
                let r = p.radius[i];
                let delta = w.overlap(&p.pos[i], r);
                if delta <= 0.0 {
                    if fric {
                        fsv[i] = Vec3::zeros();
                    }
                    continue;
                }
                let kn = wall_stiffness(law.young, r);
                let fnw = kn * delta;
                let mut f = nw * fnw;
                energy += fnw * delta * 0.5;
                if fric {
                    let ks = law.ratio * kn;
                    let l = r - 0.5 * delta;
                    let mut vc = p.vel[i];
                    if ROT {
                        vc += p.angvel[i].cross(&(-nw * l));
                    }
                    let vt = vc - nw * vc.dot(&nw);
                    let mut fs = fsv[i] - vt * (ks * dt);
                    fs -= nw * fs.dot(&nw);
                    let lim = w.friction * fnw;
                    let s = fs.norm();
                    if s > lim {
                        let slipped = fs * (1.0 - lim / s);
                        self.friction_work += slipped.norm() * vt.norm() * dt;
                        fs *= lim / s;
                    }
                    fsv[i] = fs;
                    energy += fs.norm_squared() / (2.0 * ks);
                    f += fs;
                    if ROT {
                        p.torque[i] += (-nw * l).cross(&fs);
                    }
                }
                p.force[i] += f;
                wf -= f;
                wk += kn;
                wkd += kn * delta;
                wc += 1;
            }
            w.force = wf;
            w.stiffness = wk;
            w.contacts = wc;
            // Σ k·δ / Σ k: the wall contacts are numerical springs, not rock (see Wall docs).
            w.penetration = if wk > 0.0 { wkd / wk } else { 0.0 };
        }
        self.wall_energy = energy;
        // Kept for the Love–Weber stress of particles touching a wall (clone_from reuses the
        // allocation: no allocation per step once the wall set is known).
        self.last_walls.clone_from(&boundary.walls);
    }

    /// Lists the candidate particles of every wall when the neighbour list was rebuilt, the
    /// wall set changed or a wall moved more than half a skin (see the module docs).
    pub(super) fn refresh_wall_candidates(&mut self, boundary: &Boundary) {
        let half = 0.5 * self.skin;
        let same = self.wall_ref.len() == boundary.walls.len()
            && boundary
                .walls
                .iter()
                .zip(&self.wall_ref)
                .all(|(w, &(axis, sign, pos))| {
                    w.axis == axis && w.sign() == sign && (w.pos - pos).abs() <= half
                });
        if same && !self.wall_stale {
            return;
        }
        let p = &self.state.particles;
        let n = p.len();
        let margin = 1.5 * self.skin;
        self.wall_ref.clear();
        self.wall_ref
            .extend(boundary.walls.iter().map(|w| (w.axis, w.sign(), w.pos)));
        self.wall_cand.resize(boundary.walls.len(), Vec::new());
        for (wi, w) in boundary.walls.iter().enumerate() {
            let c = &mut self.wall_cand[wi];
            c.clear();
            c.extend(
                (0..n as u32)
                    .filter(|&i| w.overlap(&p.pos[i as usize], p.radius[i as usize]) > -margin),
            );
            // A particle leaving the list has no contact: its shear history is dropped.
            if let Some(fsv) = self.wall_fs.get_mut(wi) {
                if fsv.len() == n {
                    let mut j = 0;
                    for (i, fs) in fsv.iter_mut().enumerate() {
                        if j < c.len() && c[j] as usize == i {
                            j += 1;
                        } else {
                            *fs = Vec3::zeros();
                        }
                    }
                }
            }
        }
        self.wall_stale = false;
    }
}

/// Normal stiffness of a sphere–wall contact, Yade's for box and wall contacts: `k_n = Y·R`
/// (see the module docs). The wall force and the Love–Weber stress both use it.
#[inline]
pub(super) fn wall_stiffness(young: f64, r: f64) -> f64 {
    young * r
}
