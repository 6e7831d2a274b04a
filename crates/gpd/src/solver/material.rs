//! Particle pass: per particle, over its active pairs and its image pairs, the velocity
//! gradient L_i = Σ_j V_j (v_j − v_i) ⊗ ∇̃_iW_ij and continuity dρ_i/dt = Σ_j m_j v_ij·∇̃_iW_ij
//! (∇̃ = B_i∇ with kernel correction, ∇ without); strain rate ε̇ = ½(L + Lᵀ), spin
//! Ω = ½(L − Lᵀ); Jaumann update dS̃/dt = 2G(ε̇ − ⅓tr ε̇ I) + S̃Ωᵀ + ΩS̃ (S̃ kept symmetric and
//! traceless); p̃ = K(ρ/ρ0 − 1); the cell stretches λ_a from L_aa; with a strength criterion,
//! the damage law on the effective stress −p̃I + S̃ and the crack crossing; nominal
//! σ = −pI + S (tension positive) with S = (1 − D)S̃ and p = (1 − D)p̃, or p = p̃ under
//! compression when closed cracks carry pressure (`unilateral`); then σ/ρ² and C_i for the
//! momentum sum. A copy pass refreshes the volumes, the crack flags and m_i/V_i for the next pair
//! loops.

use super::cracks::broken_open;
use super::images::{image_vel, unpack};
use super::tensor::{add_outer, mat_vec};
use super::GpdSolver;
use crate::damage::Site;
use crate::state::Props;
use rayon::prelude::*;
use saxum_core::{stress, CrackMode, Mat3};

impl GpdSolver {
    pub(super) fn material_pass<const KC: bool, const DMG: bool>(&mut self, dt: f64) {
        let p = &self.st.particles;
        let (pos, pos0, vel, mass) = (&p.pos, &p.pos0, &p.vel, &p.mass);
        let (vol, cracked, props) = (&self.st.vol, &self.st.cracked, &self.st.props);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad, gwall) = (&self.gstart, &self.gpair, &self.ggrad, &self.gwall);
        let bm = self.bmat.as_deref();
        let crit = self.crit.as_deref();
        let law = self.law;
        let nu = self.poisson;
        let (cells, dx) = (self.irr.as_ref().map(|g| &g.cell[..]), self.st.dx);
        let site_of = |i: usize| site(props, cells, dx, i);
        self.st
            .mat
            .par_iter_mut()
            .zip(self.st.sig_rho2.par_iter_mut())
            .zip(self.cmat.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((ms, sr), cm))| {
                let vi = vel[i];
                let bi = if KC {
                    bm.map(|b| b[i]).unwrap_or_else(Mat3::identity)
                } else {
                    Mat3::identity()
                };
                let mut l = Mat3::zeros();
                let mut drho = 0.0;
                for sl in Self::active(slots, sstart, i) {
                    let j = sl.j as usize;
                    if DMG && broken_open(i, j, pos, pos0, cracked) {
                        continue;
                    }
                    let g = if KC { mat_vec(&bi, &sl.g) } else { sl.g };
                    let dv = vel[j] - vi;
                    add_outer(&mut l, &(dv * vol[j]), &g);
                    drho -= mass[j] * dv.dot(&g);
                }
                for k in gstart[i] as usize..gstart[i + 1] as usize {
                    let (_, j, code) = gpair[k];
                    let g = if KC {
                        mat_vec(&bi, &ggrad[k])
                    } else {
                        ggrad[k]
                    };
                    let dv = image_vel(vel[j as usize], unpack(code), gwall) - vi;
                    let j = j as usize;
                    add_outer(&mut l, &(dv * vol[j]), &g);
                    drho -= mass[j] * dv.dot(&g);
                }
                let pr = &props[i];
                let eps = 0.5 * (l + l.transpose());
                let om = 0.5 * (l - l.transpose());
                let tr = eps.trace();
                let dev = eps - Mat3::identity() * (tr / 3.0);
                let ds = dev * (2.0 * pr.shear) + ms.s * om.transpose() + om * ms.s;
                ms.s += ds * dt;
                // Keep S̃ symmetric and traceless against round-off.
                ms.s = 0.5 * (ms.s + ms.s.transpose());
                let t = ms.s.trace() / 3.0;
                ms.s -= Mat3::identity() * t;
                ms.rho += drho * dt;
                for a in 0..3 {
                    ms.stretch[a] *= 1.0 + l[(a, a)] * dt;
                }
                ms.p = pr.bulk * (ms.rho / pr.rho0 - 1.0);
                ms.crossed = 0;
                let sig = if DMG {
                    if let Some(c) = crit {
                        let eff = ms.s - Mat3::identity() * ms.p;
                        let s = stress::rock_principal(&eff);
                        let d0 = ms.d;
                        let site = site_of(i);
                        let (dn, mode) = law.update(d0, s, site, nu, c, &mut ms.eps_c0);
                        if dn > d0 {
                            ms.d = dn;
                            if !cracked[i] && law.cracked(dn, ms.eps_c0, site) {
                                ms.crossed = match mode {
                                    Some(CrackMode::Tensile) => 1,
                                    _ => 2,
                                };
                            }
                        }
                    }
                    let om1 = 1.0 - ms.d;
                    let pn = if law.unilateral && ms.p > 0.0 {
                        ms.p
                    } else {
                        om1 * ms.p
                    };
                    ms.s * om1 - Mat3::identity() * pn
                } else {
                    ms.s - Mat3::identity() * ms.p
                };
                *sr = sig / (ms.rho * ms.rho);
                *cm = if KC { *sr * bi } else { *sr };
            });
        // Copy pass: volumes and crack flags for the next pair loops.
        let mass = &self.st.particles.mass;
        let (mat, props) = (&self.st.mat, &self.st.props);
        let site_of = |i: usize| site(props, cells, dx, i);
        self.st
            .vol
            .par_iter_mut()
            .zip(self.st.cracked.par_iter_mut())
            .zip(self.dens.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((v, c), dn))| {
                *v = mass[i] / mat[i].rho;
                *c = law.cracked(mat[i].d, mat[i].eps_c0, site_of(i));
                *dn = mass[i] / *v;
            });
    }
}

/// The damage law's constants of particle i: E_i, w_S and its cell size (`cells`, or the
/// lattice spacing `dx`).
#[inline]
fn site(props: &[Props], cells: Option<&[f64]>, dx: f64, i: usize) -> Site {
    Site {
        young: props[i].young,
        strength: props[i].strength,
        size: cells.map_or(dx, |c| c[i]),
    }
}
