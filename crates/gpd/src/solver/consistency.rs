//! Zeroth-order residual of the momentum sum (`GpdConfig::momentum` = `Consistent`; the
//! equations and sources in [`crate::config::MomentumForm`]).
//!
//! Two sums of m_j (B_i + B_j)∇_iW_ij are formed over the real pairs and the images of six
//! walls: the walls in contact where they are, and on the faces without one a plane at the
//! outermost deformed cell face of the particles, λ_i·s_i/2 from the centre, as the wall
//! contact rule puts a wall (the image machinery of `images.rs`):
//! * r_i with the B_i of the run (the kernel correction over the real pairs and the images
//!   of the walls in contact), of a virtual image (across a free face) only the components
//!   along the axes it is mirrored across;
//! * n_i with B from every face mirrored, all components: the particle-scale noise of the
//!   irregular set, without the truncation of the support at the free faces.
//!
//! q_i takes r_i's components, except along the normal of a free face that the particle's
//! support crosses, where it takes n_i's. A uniform stress σ then leaves
//! F_i^sym − m_i (σ/ρ²)·q_i: zero on a particle with a full support; at a free face no
//! tangential force (r_i there holds the tangential noise of the truncated support) and the
//! normal force of the symmetric form less its noise, σ·(Σ_real − n_i) along the normal,
//! the free-face traction of the antisymmetric form, whose free-cube wave speed is exact
//! (the normal components of r_i there, the mirrored exterior's traction with the run's
//! truncated-support B, stiffen a free face: c_p +7.6% on the free 8,000-sphere cube;
//! docs/validation.md). q and the wall-load factors κ are computed from the current
//! positions at the first step, when a wall comes into or out of contact, and when the
//! stretch of some undamaged particle along an axis has changed by more than
//! `GpdConfig::residual_refresh` since the last computation, and kept in between. The
//! stretches follow the normal strains along the axes (those of the box tests); shear
//! strain and rotation of the specimen do not trigger a computation. On a cylinder, whose
//! curved face is not a box face, q_i = 0 on the particles whose support reaches that face.

use super::images::{face_gap, image_tensor, unpack, NONE};
use super::tensor::mat_vec;
use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::boundary::{Side, Wall};
use saxum_core::specimen::{Shape, Specimen};
use saxum_core::{Boundary, Mat3, Vec3};

/// The residual of the `Consistent` form and when it was computed.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct Residual {
    /// q_i in slot order.
    pub q: Vec<Vec3>,
    /// The wall contact flags q was computed for (None: not yet).
    key: Option<Vec<bool>>,
    /// Particles left without the correction (support reaching a curved face).
    skip: Vec<bool>,
    /// Per wall slot: the face area over the image load of a unit uniform normal stress
    /// (1 for a wall out of contact), the factor of the wall's measured load.
    pub kappa: Vec<f64>,
    /// The stretches λ_i when q was computed.
    stretch_ref: Vec<Vec3>,
    /// The strain tolerance ε_q (`GpdConfig::residual_refresh`; from the scene, not the
    /// checkpoint).
    #[serde(skip)]
    pub tol: f64,
    /// Number of computations of q.
    pub refreshes: u64,
}

impl Residual {
    /// The residual state of the particles at `pos` with smoothing lengths `h_of(i)`.
    pub(super) fn new(
        spec: &Specimen,
        pos: &[Vec3],
        h_of: impl Fn(usize) -> f64,
        tol: f64,
    ) -> Residual {
        let skip = (0..pos.len())
            .map(|i| match spec.shape {
                Some(Shape::Cylinder { radius, axis, .. }) => {
                    let a = axis.min(2);
                    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                    (pos[i][u] - radius).hypot(pos[i][v] - radius) + 2.0 * h_of(i) > radius
                }
                _ => false,
            })
            .collect();
        Residual {
            q: vec![Vec3::zeros(); pos.len()],
            key: None,
            skip,
            kappa: Vec::new(),
            stretch_ref: Vec::new(),
            tol,
            refreshes: 0,
        }
    }
}

impl GpdSolver {
    /// True when q must be recomputed: the wall contacts differ from those it was computed
    /// for, or some undamaged particle's stretch along an axis has changed by more than the
    /// tolerance since (a max-reduction: independent of the thread count).
    fn residual_stale(&self, res: &Residual) -> bool {
        if res.key.as_deref() != Some(self.gon.as_slice()) {
            return true;
        }
        let mat = &self.st.mat;
        if res.stretch_ref.len() != mat.len() {
            return true;
        }
        let tol = res.tol;
        if tol <= 0.0 {
            return true;
        }
        mat.par_iter()
            .zip(res.stretch_ref.par_iter())
            .with_min_len(4096)
            .any(|(m, l0)| m.d == 0.0 && (m.stretch - l0).amax() > tol)
    }

    /// Recomputes q from the current positions when it is stale (after the images of the
    /// step are built).
    pub(super) fn refresh_residual(&mut self, boundary: &Boundary) {
        let Some(res) = &self.q0 else { return };
        if !self.residual_stale(res) {
            return;
        }
        // B of the run: the real pairs and the images of the walls in contact.
        self.pair_pass();
        if self.opts.correction {
            self.correction_pass::<false>();
        }
        let b_run = self.bmat.clone();
        let gon_run = self.gon.clone();
        let (b6, free) = self.mirror_box(boundary);
        self.gon = vec![true; b6.walls.len()];
        self.gkey = None;
        self.build_images(&b6);
        // B with every face mirrored (B of the run inside and at the walls in contact).
        if self.opts.correction {
            self.correction_pass::<false>();
        }
        let b_box = self.bmat.clone();
        let p = &self.st.particles;
        let mass = &p.mass;
        let bm = b_run.as_deref();
        let bx = b_box.as_deref();
        let bx_of = |i: usize| bx.map_or(Mat3::identity(), |b| b[i]);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad) = (&self.gstart, &self.gpair, &self.ggrad);
        let b_of = |i: usize| bm.map_or(Mat3::identity(), |b| b[i]);
        let res = self.q0.as_mut().expect("checked above");
        let skip = &res.skip;
        res.q.par_iter_mut().enumerate().for_each(|(i, qi)| {
            *qi = Vec3::zeros();
            if skip[i] {
                return;
            }
            // r over the run's B, n over the mirrored B; `normal[a]`: the support crosses a
            // free face normal to axis a.
            let (mut r, mut n) = (Vec3::zeros(), Vec3::zeros());
            let mut normal = [false; 3];
            let (bi, bxi) = (b_of(i), bx_of(i));
            for sl in Self::active(slots, sstart, i) {
                let j = sl.j as usize;
                r += mat_vec(&(bi + b_of(j)), &sl.g) * mass[j];
                n += mat_vec(&(bxi + bx_of(j)), &sl.g) * mass[j];
            }
            for k in gstart[i] as usize..gstart[i + 1] as usize {
                let (_, j, code) = gpair[k];
                let j = j as usize;
                let code = unpack(code);
                let c = mat_vec(&(bi + image_tensor(&b_of(j), code)), &ggrad[k]) * mass[j];
                n += mat_vec(&(bxi + image_tensor(&bx_of(j), code)), &ggrad[k]) * mass[j];
                // An image across a free face: only its components along the free axes
                // it is mirrored across count in r (the traction normal to the face).
                let across = code.map(|w| w != NONE && free[w as usize]);
                if across.iter().any(|&a| a) {
                    for (a, &on) in across.iter().enumerate() {
                        if on {
                            r[a] += c[a];
                            normal[a] = true;
                        }
                    }
                } else {
                    r += c;
                }
            }
            for a in 0..3 {
                qi[a] = if normal[a] { n[a] } else { r[a] };
            }
        });
        res.key = Some(gon_run.clone());
        res.stretch_ref.clear();
        res.stretch_ref
            .extend(self.st.mat.iter().map(|m| m.stretch));
        res.refreshes += 1;
        // Back to the images of the run.
        self.gon = gon_run;
        self.gkey = None;
        self.build_images(boundary);
        let kappa = self.wall_load_factors(boundary, &b6, b_run.as_deref());
        self.q0.as_mut().expect("checked above").kappa = kappa;
        if let Some(b) = b_run {
            self.bmat = Some(b);
        }
    }

    /// Per wall slot of `boundary`: κ_k = A_k/A_k^img, A_k the face area of the mirror box
    /// `b6` across the wall's axis and A_k^img the normal image load (images of this step)
    /// of a unit uniform normal stress e_a⊗e_a, Σ m_i m_j (N/ρ_i² B_i + N/ρ_j² B_j')∇W_ij'
    /// over the image pairs across wall k. The images of a packing's rough face under-count
    /// its area (the surface particles do not all reach the wall), so the bare image load
    /// of the `Consistent` form, whose near-wall particles balance a uniform stress against
    /// their residual rather than against the images, reads low; κ_k makes it σ·A_k.
    fn wall_load_factors(
        &self,
        boundary: &Boundary,
        b6: &Boundary,
        bm: Option<&[Mat3]>,
    ) -> Vec<f64> {
        let p = &self.st.particles;
        let (mass, mat) = (&p.mass, &self.st.mat);
        let b_of = |i: usize| bm.map_or(Mat3::identity(), |b| b[i]);
        let mut load = vec![0.0; boundary.walls.len()];
        for (k, &(i, j, code)) in self.gpair.iter().enumerate() {
            let (i, j, code) = (i as usize, j as usize, unpack(code));
            for (ax, &slot) in code.iter().enumerate() {
                if slot == NONE {
                    continue;
                }
                let bj = image_tensor(&b_of(j), code);
                let g = self.ggrad[k];
                // Row `ax` of (N/ρ_i² B_i + N/ρ_j² B_j')·g, N = e_a⊗e_a.
                let (ri, rj) = (mat[i].rho, mat[j].rho);
                let f = mat_vec(&b_of(i), &g)[ax] / (ri * ri) + mat_vec(&bj, &g)[ax] / (rj * rj);
                load[slot as usize] += f * mass[i] * mass[j];
            }
        }
        boundary
            .walls
            .iter()
            .zip(&load)
            .map(|(w, &l)| {
                let ax = w.axis;
                let (u, v) = ((ax + 1) % 3, (ax + 2) % 3);
                let ext = |a: usize| (b6.walls[2 * a + 1].pos - b6.walls[2 * a].pos).abs();
                let area = ext(u) * ext(v);
                if l.abs() > 0.0 {
                    area / l.abs()
                } else {
                    1.0
                }
            })
            .collect()
    }

    /// Six walls for the mirror images of q: a wall of `boundary` in contact where there is
    /// one, otherwise a wall at the outermost deformed cell face of the particles.
    fn mirror_box(&self, boundary: &Boundary) -> (Boundary, Vec<bool>) {
        let p = &self.st.particles;
        let mat = &self.st.mat;
        let mut b = Boundary::default();
        let mut free = Vec::with_capacity(6);
        for ax in 0..3 {
            for side in [Side::Low, Side::High] {
                let held = boundary
                    .walls
                    .iter()
                    .zip(&self.gon)
                    .find(|(w, &on)| on && w.active && w.axis == ax && w.side == side);
                free.push(held.is_none());
                let w = match held {
                    Some((w, _)) => w.clone(),
                    None => {
                        let mut w = Wall::new(ax, side, 0.0);
                        // The plane where the first cell face touches: gap 0 at the
                        // outermost particle.
                        w.pos = match side {
                            Side::Low => f64::INFINITY,
                            Side::High => f64::NEG_INFINITY,
                        };
                        for i in 0..p.len() {
                            // face_gap(x, λ, w, half) = sign·(x − pos) − half·λ; solve = 0.
                            let half = 0.5 * self.cell(i) * mat[i].stretch[ax];
                            let at = p.pos[i][ax] - w.sign() * half;
                            w.pos = match side {
                                Side::Low => w.pos.min(at),
                                Side::High => w.pos.max(at),
                            };
                        }
                        debug_assert!((0..p.len()).all(|i| face_gap(
                            &p.pos[i],
                            &mat[i].stretch,
                            &w,
                            0.5 * self.cell(i)
                        ) >= -1e-12));
                        w
                    }
                };
                b.walls.push(w);
            }
        }
        (b, free)
    }
}
