//! Momentum: F_i = m_i Σ_j m_j (C_i + C_j − Π_ij I + f_ijⁿ(R_i + R_j))·∇W_ij plus the image
//! forces, with C_i = σ_i/ρ_i² (σ_i/ρ_i² B_i with kernel correction, work-conjugate to the
//! corrected L). The pass is generic over its pair terms ([`super::terms`]: artificial
//! viscosity Π_ij, artificial stress R) and damage (an opening broken pair drops out, a closed
//! one carries no artificial stress); without terms and damage it forms
//! C_i·Σ_j m_j ∇W_ij + Σ_j C_j (m_j ∇W_ij) in scalar accumulators (fewer operations per pair).
//! With the `Consistent` form (`consistency.rs`) each particle's force is reduced by
//! m_i (σ̄_i/ρ̄_i²)·q_i, σ̄/ρ̄² the Shepard average of σ/ρ² over the support, except on
//! particles whose damage reached the crack damage.
//! The pass also sums the power its pair terms take from the particles (viscous dissipation,
//! work against the artificial stress) per particle, then serially in slot order.

use super::tensor::mat_vec;
use super::terms::{MomentumTerm, Pair, PairCtx, PairPower};
use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::Vec3;

impl GpdSolver {
    /// Returns the power taken from the particles by the pair terms (W, per kind,
    /// [`MomentumTerm::add`]), summed in slot order.
    pub(super) fn momentum_pass<T: MomentumTerm, const DMG: bool>(
        &mut self,
        terms: &T,
    ) -> PairPower {
        let p = &mut self.st.particles;
        let (pos, pos0, vel, mass) = (&p.pos, &p.pos0, &p.vel, &p.mass);
        let (cracked, props, dens) = (&self.st.cracked, &self.st.props, &self.dens);
        let (slots, sstart, cmat) = (&self.slots, &self.sstart, &self.cmat);
        let sf = &self.sf;
        let (gstart, gforce) = (&self.gstart, &self.gforce);
        let ra = self.rart.as_deref();
        let q0 = self.q0.as_ref().map(|r| &r.q[..]);
        let sbar = if q0.is_some() {
            smoothed(
                &self.st.sig_rho2,
                pos,
                &self.st.vol,
                slots,
                sstart,
                &self.kernel,
                self.irr.as_ref().map_or(&[][..], |g| &g.h),
            )
        } else {
            Vec::new()
        };
        let sbar = &sbar;
        let ctx = PairCtx {
            pos,
            vel,
            props,
            dens,
            ra,
            sf,
            h: self.kernel.h,
            hs: self.irr.as_ref().map_or(&[][..], |g| &g.h),
        };
        let power = &mut self.power;
        power.resize(p.force.len(), PairPower::default());
        p.force
            .par_iter_mut()
            .zip(power.par_iter_mut())
            .enumerate()
            .for_each(|(i, (f, pw))| {
                let ci = cmat[i];
                let mut acc = Vec3::zeros();
                let mut pp = PairPower::default();
                if !(T::ANY || DMG) {
                    // Plain elastic pairs: Σ_j m_j (C_i + C_j) g_ij = C_i Σ_j m_j g_ij +
                    // Σ_j C_j (m_j g_ij), fewer operations per pair, accumulated in scalars.
                    let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
                    let (mut ax, mut ay, mut az) = (0.0, 0.0, 0.0);
                    for sl in Self::active(slots, sstart, i) {
                        let j = sl.j as usize;
                        let m = mass[j];
                        let (gx, gy, gz) = (sl.g.x * m, sl.g.y * m, sl.g.z * m);
                        sx += gx;
                        sy += gy;
                        sz += gz;
                        let c = &cmat[j];
                        ax += c[(0, 0)] * gx + c[(0, 1)] * gy + c[(0, 2)] * gz;
                        ay += c[(1, 0)] * gx + c[(1, 1)] * gy + c[(1, 2)] * gz;
                        az += c[(2, 0)] * gx + c[(2, 1)] * gy + c[(2, 2)] * gz;
                    }
                    acc = Vec3::new(ax, ay, az) + ci * Vec3::new(sx, sy, sz);
                }
                let row0 = sstart[i] as usize;
                for (k, sl) in Self::active(slots, sstart, i)
                    .iter()
                    .enumerate()
                    .filter(|_| T::ANY || DMG)
                {
                    let j = sl.j as usize;
                    let mut brk = false;
                    if DMG && cracked[i] && cracked[j] {
                        if (pos[i] - pos[j]).norm_squared() >= (pos0[i] - pos0[j]).norm_squared() {
                            continue;
                        }
                        brk = true;
                    }
                    let g = sl.g;
                    // σ_i/ρ_i² B_i + σ_j/ρ_j² B_j (work-conjugate to the corrected L), or
                    // σ_i/ρ_i² + σ_j/ρ_j² without correction.
                    let mut t = ci + cmat[j];
                    let mut pj = PairPower::default();
                    let q = Pair {
                        i,
                        j,
                        slot: row0 + k,
                        broken: brk,
                        g,
                    };
                    terms.add(&ctx, &q, &mut t, &mut pj);
                    let a = mat_vec(&t, &g);
                    acc += a * mass[j];
                    pp += pj.scaled(mass[j]);
                }
                *f = acc * mass[i];
                *pw = pp.scaled(0.5 * mass[i]);
                if let Some(q) = q0 {
                    if !(DMG && cracked[i]) {
                        *f -= mat_vec(&sbar[i], &q[i]) * mass[i];
                    }
                }
                for gf in &gforce[gstart[i] as usize..gstart[i + 1] as usize] {
                    *f += gf;
                }
            });
        let mut total = PairPower::default();
        for &pw in &self.power {
            total += pw;
        }
        total
    }
}

/// The Shepard average of `c` over each particle's support (itself included).
fn smoothed(
    c: &[saxum_core::Mat3],
    pos: &[Vec3],
    vol: &[f64],
    slots: &[super::pairs::Slot],
    sstart: &[u32],
    kern: &crate::kernel::Kernel,
    hs: &[f64],
) -> Vec<saxum_core::Mat3> {
    (0..c.len())
        .into_par_iter()
        .map(|i| {
            let k0 = kern.with_h(super::terms::pair_h(hs, kern.h, i, i));
            let w0 = vol[i] * k0.w(0.0);
            let (mut a, mut ws) = (c[i] * w0, w0);
            for sl in GpdSolver::active(slots, sstart, i) {
                let j = sl.j as usize;
                let k = kern.with_h(super::terms::pair_h(hs, kern.h, i, j));
                let w = vol[j] * k.w((pos[i] - pos[j]).norm());
                a += c[j] * w;
                ws += w;
            }
            a / ws
        })
        .collect()
}
