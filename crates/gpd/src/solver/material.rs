//! Particle pass: per particle, over its active pairs and its image pairs, the velocity
//! gradient L_i = Σ_j V_j (v_j − v_i) ⊗ ∇̃_iW_ij and continuity dρ_i/dt = Σ_j m_j v_ij·∇̃_iW_ij
//! (∇̃ = B_i∇ with kernel correction, ∇ without); strain rate ε̇ = ½(L + Lᵀ), spin
//! Ω = ½(L − Lᵀ); Jaumann update dS̃/dt = 2G(ε̇ − ⅓tr ε̇ I) + S̃Ωᵀ + ΩS̃ (S̃ kept symmetric and
//! traceless); p̃ = K(ρ/ρ0 − 1); the cell stretches λ_a from L_aa; with a strength criterion,
//! the damage law on the effective stress −p̃I + S̃ and the crack crossing; nominal
//! σ = −pI + S (tension positive) with S = (1 − D)S̃ and p = (1 − D)p̃, or p = p̃ under
//! compression when closed cracks carry pressure (`unilateral`); then σ/ρ² and C_i for the
//! momentum sum. A copy pass refreshes the volumes, the damage and m_i/V_i for the next pair
//! loops.

use super::cracks::broken_open;
use super::images::{image_vel, unpack};
use super::tensor::{add_outer, mat_vec};
use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::{stress, CrackMode, Mat3};

impl GpdSolver {
    pub(super) fn material_pass<const KC: bool, const DMG: bool>(&mut self, dt: f64) {
        let p = &self.st.particles;
        let (pos, pos0, vel, mass) = (&p.pos, &p.pos0, &p.vel, &p.mass);
        let (vol, dmg, props) = (&self.st.vol, &self.st.dmg, &self.st.props);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad, gwall) = (&self.gstart, &self.gpair, &self.ggrad, &self.gwall);
        let bm = self.bmat.as_deref();
        let crit = self.crit.as_deref();
        let law = self.law;
        let nu = self.poisson;
        let cd = law.crack_damage;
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
                    if DMG && broken_open(i, j, pos, pos0, dmg, cd) {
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
                        let (dn, mode) =
                            law.update(d0, s, pr.young, nu, c, pr.strength, &mut ms.eps_c0);
                        if dn > d0 {
                            ms.d = dn;
                            if d0 < cd && dn >= cd {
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
        // Copy pass: volumes and damage for the next pair loops.
        let mass = &self.st.particles.mass;
        let mat = &self.st.mat;
        self.st
            .vol
            .par_iter_mut()
            .zip(self.st.dmg.par_iter_mut())
            .zip(self.dens.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((v, d), dn))| {
                *v = mass[i] / mat[i].rho;
                *d = mat[i].d;
                *dn = mass[i] / *v;
            });
    }
}
