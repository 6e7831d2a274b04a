//! **Cracks \[reconstructed\]**: a pair is *broken* when both particles are cracked
//! ([`DamageLaw::cracked`](crate::damage::DamageLaw::cracked): D ≥ `crack_damage`, or at the
//! end of the softening with the crack-band law). A broken pair interacts only while it is closed (|x_ij| < |X_ij|, the
//! reference distance): an opening broken pair drops out of L, continuity, the kernel
//! correction and the momentum sum (pair weight 0); a closed one transmits the (mostly
//! compressive) stress of its damaged particles. The artificial stress is off across broken
//! pairs. One [`CrackEvent`] is logged per pair that breaks (pairs within the support 2h in
//! the reference configuration), with the mode of the branch that damaged the particle
//! completing the pair, and the area s̄_ij^(d−1) of the pair's mean cell size
//! (s̄_ij = (s_i + s_j)/2: dx on a lattice).

use super::GpdSolver;
use saxum_core::{CrackEvent, CrackMode, Vec3};

impl GpdSolver {
    pub(super) fn log_cracks(&mut self) {
        let p = &self.st.particles;
        let dim = self.st.dim as i32;
        for i in 0..p.len() {
            let c = self.st.mat[i].crossed;
            if c == 0 {
                continue;
            }
            for &j in self.list.neighbours(i) {
                let j = j as usize;
                if !self.st.cracked[j]
                    || (p.pos0[i] - p.pos0[j]).norm_squared() >= self.support(i, j).powi(2)
                {
                    continue;
                }
                let cj = self.st.mat[j].crossed;
                if cj != 0 && p.id[j] < p.id[i] {
                    continue; // logged from j
                }
                let mode = if cj != 0 && p.id[j] < p.id[i] { cj } else { c };
                let xij = p.pos[j] - p.pos[i];
                let r = xij.norm().max(1e-300);
                let mid = 0.5 * (p.pos[i] + p.pos[j]);
                self.cracks.push(CrackEvent {
                    step: self.steps,
                    time: self.time,
                    pos: [mid.x, mid.y, mid.z],
                    mode: if mode == 1 {
                        CrackMode::Tensile
                    } else {
                        CrackMode::Shear
                    },
                    normal: [xij.x / r, xij.y / r, xij.z / r],
                    area: (0.5 * (self.cell(i) + self.cell(j))).powi(dim - 1),
                    ids: [p.id[i].min(p.id[j]), p.id[i].max(p.id[j])],
                });
            }
        }
    }
}

/// True when the pair (i, j) is broken and opening.
#[inline(always)]
pub(super) fn broken_open(
    i: usize,
    j: usize,
    pos: &[Vec3],
    pos0: &[Vec3],
    cracked: &[bool],
) -> bool {
    cracked[i]
        && cracked[j]
        && (pos[i] - pos[j]).norm_squared() >= (pos0[i] - pos0[j]).norm_squared()
}
