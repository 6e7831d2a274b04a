//! Pair rows and the pair pass.
//!
//! Each particle owns a row of slots: its listed neighbours plus one spare slot (rows at
//! `sstart`, sized at setup and at neighbour-list rebuilds). The pair pass writes the listed
//! (directed) pairs within the support 2h to the front of the row, with ∇_iW_ij (and the
//! W-ratio f_ijⁿ = (W(r_ij)/W(dx))ⁿ when the artificial stress is on), and the active count in
//! the row's last slot; the Verlet skin pairs drop out here. The following passes read the
//! active part of each row. On an irregular set (`setup.rs`) the pair kernel has the
//! symmetric h_ij = (h_i + h_j)/2, support 2h_ij, and f_ij = W(r_ij; h_ij)/W(h_ij/h_over_dx;
//! h_ij) (the reference distance is the pair's mean cell size); on a lattice one kernel of
//! uniform h serves every pair (the same loop without the per-pair kernel).
//!
//! **Gradient cache** (`gradient_refresh` ε > 0): the pass is skipped until some particle has
//! moved more than ε·dx/2 since it last ran or the neighbour list was rebuilt: no pair
//! separation has then changed by more than ε·dx, and the gradient error is O(ε·dx/h)
//! (measured: bar period identical to 2e-10, plate periods to 4 digits, true-triaxial peak
//! −0.04% at ε = 0.01).

use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::Vec3;

impl GpdSolver {
    pub(super) fn rebuild_if_needed(&mut self, force: bool) {
        let p = &self.st.particles;
        let rebuilt = if force {
            self.list.rebuild(&p.pos, &p.radius);
            true
        } else {
            self.list.update(&p.pos, &p.radius)
        };
        if rebuilt {
            self.list_epoch += 1;
            let n = p.len();
            let len = self.list.len();
            self.sstart.clear();
            self.sstart
                .extend((0..=n).map(|i| self.list.start[i] + i as u32));
            self.slots.clear();
            self.slots.reserve(len + n);
            if self.opts.art_stress.is_some() {
                self.sf.clear();
                self.sf.resize(len + n, 0.0);
            }
            for i in 0..n {
                let c = self.list.neighbours(i).len() + 1;
                self.slots.extend(std::iter::repeat_n(
                    Slot {
                        j: 0,
                        g: Vec3::zeros(),
                    },
                    c,
                ));
            }
        }
    }

    /// Pair pass: the listed pairs within the support, with ∇_iW_ij (and f_ijⁿ), compacted
    /// to the front of each particle's row.
    pub(super) fn pair_pass(&mut self) {
        if self.irr.is_some() {
            self.pair_pass_with::<true>();
        } else {
            self.pair_pass_with::<false>();
        }
    }

    /// The pair pass with one kernel (`VAR` false) or the pair kernels of h_ij.
    fn pair_pass_with<const VAR: bool>(&mut self) {
        let pos = &self.st.particles.pos;
        let kern = self.kernel;
        let hs = self.irr.as_ref().map_or(&[][..], |g| &g.h);
        let q_ref = 1.0 / self.h_over_dx;
        let list = &self.list;
        let sup2 = kern.support().powi(2);
        let art = self.opts.art_stress.map(|(_, n)| (n, 1.0 / self.w_dx));
        let n = self.sstart.len().saturating_sub(1);
        for_each_row(
            &mut self.slots,
            &mut self.sf,
            &self.sstart,
            0,
            n,
            &|i, row: &mut [Slot], rf: &mut [f64]| {
                let xi = pos[i];
                let mut c = 0;
                // Branch-free compaction: every candidate is written to the next free slot,
                // which advances only when the pair is inside the support (the skin pairs
                // are overwritten; the row has one spare slot for the count).
                for &j in list.neighbours(i) {
                    let xij = xi - pos[j as usize];
                    let r2 = xij.norm_squared();
                    let (k, sup2) = if VAR {
                        let k = kern.with_h(0.5 * (hs[i] + hs[j as usize]));
                        (k, (2.0 * k.h).powi(2))
                    } else {
                        (kern, sup2)
                    };
                    let on = r2 < sup2 && r2 > 0.0;
                    let r = r2.max(f64::MIN_POSITIVE).sqrt();
                    let s = &mut row[c];
                    s.j = j;
                    s.g = xij * k.dw_over_r(r);
                    if let Some((nexp, inv)) = art {
                        let inv = if VAR { 1.0 / k.w(k.h * q_ref) } else { inv };
                        rf[c] = (k.w(r) * inv).powf(nexp);
                    }
                    c += on as usize;
                }
                row.last_mut().unwrap().j = c as u32;
            },
        );
    }

    /// The active pairs of particle i (after the pair pass).
    #[inline]
    pub(super) fn active<'a>(slots: &'a [Slot], sstart: &[u32], i: usize) -> &'a [Slot] {
        let (a, b) = (sstart[i] as usize, sstart[i + 1] as usize);
        &slots[a..a + slots[b - 1].j as usize]
    }

    /// True when the cached pair gradients must be recomputed: always without a tolerance,
    /// after a neighbour-list rebuild, or when some particle moved more than ε·dx/2 since
    /// the last refresh (dx: the smallest cell size of an irregular set) (a max-reduction, independent of the thread count).
    pub(super) fn gradients_stale(&self) -> bool {
        if self.grad_tol2 <= 0.0 || self.grad_epoch != Some(self.list_epoch) {
            return true;
        }
        let pos = &self.st.particles.pos;
        if self.grad_ref.len() != pos.len() {
            return true;
        }
        let tol2 = self.grad_tol2;
        pos.par_iter()
            .zip(self.grad_ref.par_iter())
            .with_min_len(4096)
            .any(|(x, x0)| (x - x0).norm_squared() > tol2)
    }
}

/// Particles per task of [`for_each_row`].
const ROW_CHUNK: usize = 256;

/// Runs `f(i, row, row_f)` for the slot row of every particle in `lo..hi` (`slots` holds
/// exactly those rows; row i is `sstart[i]..sstart[i + 1]`; `fs` is the matching part of the
/// artificial-stress factors, or empty without them), in parallel over halves split at row
/// boundaries down to [`ROW_CHUNK`] particles. Rows are independent, so the result does not
/// depend on the split. The split points come from the known row offsets, so no slot is read
/// to find a row boundary.
fn for_each_row<F: Fn(usize, &mut [Slot], &mut [f64]) + Sync>(
    slots: &mut [Slot],
    fs: &mut [f64],
    sstart: &[u32],
    lo: usize,
    hi: usize,
    f: &F,
) {
    let with_f = !fs.is_empty();
    if hi - lo <= ROW_CHUNK {
        let (mut rest, mut rest_f) = (slots, fs);
        for i in lo..hi {
            let len = (sstart[i + 1] - sstart[i]) as usize;
            let (row, tail) = rest.split_at_mut(len);
            let (row_f, tail_f) = rest_f.split_at_mut(if with_f { len } else { 0 });
            f(i, row, row_f);
            (rest, rest_f) = (tail, tail_f);
        }
    } else {
        let mid = lo + (hi - lo) / 2;
        let at = (sstart[mid] - sstart[lo]) as usize;
        let (l, r) = slots.split_at_mut(at);
        let (lf, rf) = fs.split_at_mut(if with_f { at } else { 0 });
        rayon::join(
            || for_each_row(l, lf, sstart, lo, mid, f),
            || for_each_row(r, rf, sstart, mid, hi, f),
        );
    }
}

/// One pair slot of a particle's row.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub(super) struct Slot {
    /// ∇_iW_ij.
    pub(super) g: Vec3,
    /// Neighbour (the active count in the row's last slot).
    pub(super) j: u32,
}
