//! The Love–Weber stress of each particle ([`Solver::stress`]) and the particle volumes.
//!
//! `σ_i = (1/V_i)·Σ_c l_c ⊗ f_c` (tension positive), `l_c` the branch vector from the centre to
//! the contact point, `f_c` the force on i; the symmetric part is returned. `V_i` is the
//! sphere volume divided by `(1 − porosity)` (each particle owns its share of the voids), the
//! porosity being `1 − ΣV_sphere/V_box` of the specimen bounding box at setup. Contacts with
//! the rigid walls of the last step are included (branch −n_w·(R − δ/2), the wall force on
//! the particle), so that the volume average of the particle stresses balances the platen
//! loads: its normal part is `k_n·δ` with the walls' `k_n = Y·R` ([`super::walls`]).
//!
//! [`Solver::stress`]: saxum_core::Solver::stress

use super::DemSolver;
use saxum_core::{Mat3, Vec3};

impl DemSolver {
    /// The Love–Weber stress of every particle into `out` ([`Solver::stress`]).
    ///
    /// [`Solver::stress`]: saxum_core::Solver::stress
    pub(super) fn love_weber_stress(&self, out: &mut Vec<Mat3>) {
        let p = &self.state.particles;
        out.clear();
        out.resize(p.len(), Mat3::zeros());
        self.for_each_inter(|a, b, _, f| {
            if f == Vec3::zeros() {
                return;
            }
            let (la, lb) = self.levers(a, b);
            let n = (p.pos[b] - p.pos[a]) / (la + lb);
            out[a] += (n * la) * f.transpose();
            out[b] += (n * lb) * f.transpose();
        });
        // Wall contacts: branch −n_w·(R − δ/2) to the contact point, force n_w·k_n·δ (+ the
        // tangential force of a frictional wall) on the particle.
        for (wi, w) in self.last_walls.iter().enumerate() {
            if !w.active {
                continue;
            }
            let nw = w.normal();
            for &i in self.wall_cand.get(wi).map(Vec::as_slice).unwrap_or(&[]) {
                let i = i as usize;
                let r = p.radius[i];
                let delta = w.overlap(&p.pos[i], r);
                if delta <= 0.0 {
                    continue;
                }
                let mut f = nw * (super::walls::wall_stiffness(self.law.young, r) * delta);
                if let Some(fs) = self.wall_fs.get(wi).and_then(|v| v.get(i)) {
                    f += fs;
                }
                out[i] += (-nw * (r - 0.5 * delta)) * f.transpose();
            }
        }
        for (i, s) in out.iter_mut().enumerate() {
            let v = self.per_particle_volume(p.radius[i]);
            *s = 0.5 * (*s + s.transpose()) / v;
        }
    }

    /// Lever arms `(l_a, l_b)` of the pair `(a, b)` at the current positions.
    fn levers(&self, a: usize, b: usize) -> (f64, f64) {
        let p = &self.state.particles;
        let d = (p.pos[b] - p.pos[a]).norm();
        let la = 0.5 * (d + p.radius[a] - p.radius[b]);
        (la, d - la)
    }

    pub(super) fn per_particle_volume(&self, r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r / (1.0 - self.porosity)
    }
}
