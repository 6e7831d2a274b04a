//! Mirror walls \[reconstructed\] (`GpdBoundaryConfig::Mirror`, default): a frictionless
//! rigid wall is a plane of symmetry, so it is modelled with mirror images. Before the passes,
//! every particle j within the support 2h of a wall in contact gets images reflected across
//! that wall and, near edges and corners, across two or three walls of different axes:
//! position and velocity mirrored about the moving wall, same mass and volume, σ' = RσR,
//! B' = RBR (R the reflection). Image pairs (i, j') join the kernel correction, L, continuity
//! and the momentum sum of the real particle i (no artificial stress across the images); the
//! image forces are formed here, one per image pair. With the images a particle next to a
//! wall has a full support, so an elastic cube between platens measures the input E, ν and K
//! (tests/loading.rs: within 0.1% at 6 layers).
//!
//! A wall comes into contact when a particle's deformed cell face (λ_i·s_i/2 from the centre,
//! s_i the cell size: dx on a lattice, V_i^(1/3) on an irregular set; λ_i the stretch along
//! the normal integrated from L_aa) reaches it; the wall loads and the release of a wall
//! that would pull are in `walls.rs`. An image pair (i, j') has the kernel of the real pair
//! (i, j): h_ij = (h_i + h_j)/2 on an irregular set.

use super::tensor::mat_vec;
use super::terms::{pair_h, Viscosity};
use super::{GpdSolver, WallFace};
use rayon::prelude::*;
use saxum_core::neighbor::VerletList;
use saxum_core::{Boundary, Mat3, ParticleSet, Vec3};

impl GpdSolver {
    /// Mirror walls: contact states and the image pairs of this step (walls at t + dt).
    pub(super) fn build_images(&mut self, b: &Boundary) {
        self.gpair.clear();
        self.ggrad.clear();
        self.gwall.clear();
        let n = self.st.particles.len();
        self.gstart.clear();
        self.gstart.resize(n + 1, 0);
        if self.wall_face != WallFace::Mirror {
            return;
        }
        let p = &self.st.particles;
        self.gon.resize(b.walls.len(), false);
        for (k, w) in b.walls.iter().enumerate() {
            self.gwall.push((w.axis, w.pos, w.vel));
            if !w.active {
                self.gon[k] = false;
            } else if !self.gon[k] {
                let tol = 1e-9 * self.st.dx;
                self.gon[k] = (0..n).any(|i| {
                    face_gap(&p.pos[i], &self.st.mat[i].stretch, w, 0.5 * self.cell(i)) <= tol
                });
            }
        }
        let sup_max = self.max_support();
        let kern = self.kernel;
        let hs = self.irr.as_ref().map_or(&[][..], |g| &g.h);
        let gwall = &self.gwall;
        let (gon, list, walls) = (&self.gon, &self.list, &b.walls);
        // Candidate image pairs within sup + 2·skin, rebuilt with the neighbour list, when a
        // wall contact changes or a wall has moved by more than skin/2 since: a pair's image
        // distance then changes by at most skin (particles, Verlet rule) + skin (walls), so
        // the candidates hold every pair within the support. Filtering them keeps the order
        // of the full search, so the lists are the same as searching every step.
        let skin = self.list.skin;
        let stale = match &self.gkey {
            None => true,
            Some((ep, g, wp)) => {
                *ep != self.list_epoch
                    || g.as_slice() != gon.as_slice()
                    || wp.len() != walls.len()
                    || walls
                        .iter()
                        .zip(wp)
                        .any(|(w, &x)| (w.pos - x).abs() > 0.5 * skin)
            }
        };
        let nchunks = n.div_ceil(IMAGE_CHUNK);
        self.gbuf.resize_with(nchunks, Default::default);
        let reach = sup_max + 2.0 * skin;
        // Fixed chunks of particles in parallel, each into its own reused buffers, then
        // concatenated in particle order (same lists whatever the thread count).
        self.gbuf.par_iter_mut().enumerate().for_each(|(c, buf)| {
            let range = c * IMAGE_CHUNK..((c + 1) * IMAGE_CHUNK).min(n);
            if stale {
                buf.cands.clear();
                buf.ccounts.clear();
                for i in range.clone() {
                    let before = buf.cands.len();
                    image_candidates(i, p, walls, gon, list, gwall, reach, buf);
                    buf.ccounts.push((buf.cands.len() - before) as u32);
                }
            }
            buf.pairs.clear();
            buf.grads.clear();
            buf.counts.clear();
            let mut at = 0usize;
            for (i, &cn) in range.zip(&buf.ccounts) {
                let before = buf.pairs.len();
                for &(ii, j, code) in &buf.cands[at..at + cn as usize] {
                    debug_assert_eq!(ii as usize, i);
                    let xij = p.pos[i] - image_pos(p.pos[j as usize], unpack(code), gwall);
                    let r = xij.norm();
                    let k = if hs.is_empty() {
                        kern
                    } else {
                        kern.with_h(pair_h(hs, kern.h, i, j as usize))
                    };
                    // 2h_ij (= kernel.support() on a lattice).
                    if r < k.support() && r > 0.0 {
                        buf.pairs.push((ii, j, code));
                        buf.grads.push(xij * k.dw_over_r(r));
                    }
                }
                at += cn as usize;
                buf.counts.push((buf.pairs.len() - before) as u32);
            }
        });
        if stale {
            self.gkey = Some((
                self.list_epoch,
                self.gon.clone(),
                b.walls.iter().map(|w| w.pos).collect(),
            ));
        }
        let mut k = 0usize;
        for buf in &self.gbuf {
            self.gpair.extend_from_slice(&buf.pairs);
            self.ggrad.extend_from_slice(&buf.grads);
            for &c in &buf.counts {
                self.gstart[k + 1] = self.gstart[k] + c;
                k += 1;
            }
        }
        self.gforce.resize(self.gpair.len(), Vec3::zeros());
    }

    /// Forces of the images on the real particles (one entry per image pair).
    /// `visc`: the artificial viscosity of the image pairs (the momentum pass's term), with
    /// the power it dissipates per image pair in `gpower`: ½ m_i m_j Π_ij' v_ij'·∇_iW_ij',
    /// as for a particle pair. The image pair (i, j') has its mirror (j, i') in the list (the
    /// same distance), whose force is the reflection of (i, j')'s, so the two take
    /// −F_ij'·v_ij' from the particles and the wall together: the wall supplies
    /// F·v_wall in the boundary work (it carries the normal components), the particles give
    /// the rest, and half of it is booked on each entry.
    pub(super) fn image_force_pass<const KC: bool>(&mut self, visc: Option<Viscosity>) {
        if visc.is_some() {
            self.gpower.resize(self.gpair.len(), 0.0);
        } else {
            self.gpower.clear();
        }
        if self.gpair.is_empty() {
            return;
        }
        let p = &self.st.particles;
        let (pos, vel, mass) = (&p.pos, &p.vel, &p.mass);
        let (dens, props, sr) = (&self.dens, &self.st.props, &self.st.sig_rho2);
        let bm = self.bmat.as_deref();
        let (gpair, ggrad, gwall) = (&self.gpair, &self.ggrad, &self.gwall);
        let (h, hs) = (self.kernel.h, self.irr.as_ref().map_or(&[][..], |g| &g.h));
        // The force of image pair k on its real particle and the viscous power (W).
        let pair = |k: usize| -> (Vec3, f64) {
            let (i, j, code) = gpair[k];
            let (i, j, code) = (i as usize, j as usize, unpack(code));
            let g = ggrad[k];
            let sj = image_tensor(&sr[j], code);
            let mut a = if KC {
                let bm = bm.unwrap();
                mat_vec(&sr[i], &mat_vec(&bm[i], &g))
                    + mat_vec(&sj, &mat_vec(&image_tensor(&bm[j], code), &g))
            } else {
                mat_vec(&(sr[i] + sj), &g)
            };
            let mm = mass[i] * mass[j];
            let mut power = 0.0;
            if let Some(v) = visc {
                let xij = pos[i] - image_pos(pos[j], code, gwall);
                let vij = vel[i] - image_vel(vel[j], code, gwall);
                let cp = (props[i].cp, props[j].cp);
                if let Some(pi) = v.pi(xij, vij, cp, (dens[i], dens[j]), pair_h(hs, h, i, j)) {
                    a -= g * pi;
                    power = 0.5 * mm * pi * vij.dot(&g);
                }
            }
            (a * mm, power)
        };
        if visc.is_some() {
            self.gforce
                .par_iter_mut()
                .zip(self.gpower.par_iter_mut())
                .enumerate()
                .for_each(|(k, (f, pw))| (*f, *pw) = pair(k));
        } else {
            self.gforce
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, f)| *f = pair(k).0);
        }
    }
}

/// Gap between wall `w` and the near face of a particle's deformed cell (centre `x`,
/// stretches `stretch`, undeformed half cell `half`); ≤ 0 in contact.
#[inline]
pub(super) fn face_gap(x: &Vec3, stretch: &Vec3, w: &saxum_core::Wall, half: f64) -> f64 {
    let ax = w.axis;
    w.sign() * (x[ax] - w.pos) - half * stretch[ax]
}

/// No wall (in an image code).
pub(super) const NONE: u8 = u8::MAX;

/// Particles per parallel chunk of the image-pair search.
const IMAGE_CHUNK: usize = 256;

/// Per-chunk buffers of the image-pair search; `cands` (and `ccounts`) keep the image
/// candidates between rebuilds of the key (`gkey`), so they are state of the solver.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct ImageBuf {
    cands: Vec<(u32, u32, u32)>,
    ccounts: Vec<u32>,
    pairs: Vec<(u32, u32, u32)>,
    grads: Vec<Vec3>,
    counts: Vec<u32>,
}

/// The candidate image pairs of real particle `i`: every non-empty choice of at most one
/// wall in contact per axis within `reach` of `i` (single, edge and corner images), and each
/// neighbour `j` of `i` (and `i` itself) whose image lies within `reach`.
#[allow(clippy::too_many_arguments)]
fn image_candidates(
    i: usize,
    p: &ParticleSet,
    walls: &[saxum_core::Wall],
    gon: &[bool],
    list: &VerletList,
    gwall: &[(usize, f64, f64)],
    reach: f64,
    buf: &mut ImageBuf,
) {
    let mut near = [[NONE; 2]; 3];
    for (k, w) in walls.iter().enumerate() {
        let (ax, sg) = (w.axis, w.sign());
        if gon[k] && sg * (p.pos[i][ax] - w.pos) < reach {
            let e = &mut near[ax];
            e[usize::from(e[0] != NONE)] = k as u8;
        }
    }
    if near.iter().all(|e| e[0] == NONE) {
        return;
    }
    for cx in 0..3 {
        for cy in 0..3 {
            for cz in 0..3 {
                let c = [cx, cy, cz];
                if c == [0, 0, 0] {
                    continue;
                }
                let mut code = [NONE; 3];
                let mut ok = true;
                for ax in 0..3 {
                    if c[ax] > 0 {
                        code[ax] = near[ax][c[ax] - 1];
                        ok &= code[ax] != NONE;
                    }
                }
                if !ok {
                    continue;
                }
                for &j in std::iter::once(&(i as u32)).chain(list.neighbours(i)) {
                    let xij = p.pos[i] - image_pos(p.pos[j as usize], code, gwall);
                    let r = xij.norm();
                    if r < reach && r > 0.0 {
                        buf.cands.push((i as u32, j, pack(code)));
                    }
                }
            }
        }
    }
}

/// Image code: the wall slot reflected across on each axis (NONE: none), packed.
#[inline]
fn pack(c: [u8; 3]) -> u32 {
    u32::from(c[0]) | u32::from(c[1]) << 8 | u32::from(c[2]) << 16
}

#[inline]
pub(super) fn unpack(c: u32) -> [u8; 3] {
    [c as u8, (c >> 8) as u8, (c >> 16) as u8]
}

#[inline]
pub(super) fn image_pos(mut x: Vec3, code: [u8; 3], walls: &[(usize, f64, f64)]) -> Vec3 {
    for &s in &code {
        if s != NONE {
            let (ax, at, _) = walls[s as usize];
            x = mirror(x, ax, at);
        }
    }
    x
}

#[inline]
pub(super) fn image_vel(mut v: Vec3, code: [u8; 3], walls: &[(usize, f64, f64)]) -> Vec3 {
    for &s in &code {
        if s != NONE {
            let (ax, _, wv) = walls[s as usize];
            v = mirror_vel(v, ax, wv);
        }
    }
    v
}

/// `R m R` with `R` the product of the reflections in `code`: `r_ab = s_a s_b m_ab` with
/// `s_a = −1` on a mirrored axis (sign changes only, so exact).
#[inline]
pub(super) fn image_tensor(m: &Mat3, code: [u8; 3]) -> Mat3 {
    let s = code.map(|c| if c != NONE { -1.0 } else { 1.0 });
    let mut r = *m;
    for (col, sc) in r.data.0.iter_mut().zip(s) {
        for (x, sr) in col.iter_mut().zip(s) {
            *x *= sr * sc;
        }
    }
    r
}

/// `x` reflected across the plane `x[ax] = at`.
#[inline]
fn mirror(mut x: Vec3, ax: usize, at: f64) -> Vec3 {
    x[ax] = 2.0 * at - x[ax];
    x
}

/// Velocity of the image of a particle moving at `v` across a wall moving at `wv` along `ax`.
#[inline]
fn mirror_vel(mut v: Vec3, ax: usize, wv: f64) -> Vec3 {
    v[ax] = 2.0 * wv - v[ax];
    v
}
