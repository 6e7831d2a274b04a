//! Wall loads, rough platens, the penalty wall and grips.
//!
//! **Mirror walls** (the images: `images.rs`): the wall load is the sum of the normal
//! components of the image forces (slot order, serial). A wall holds while its load is
//! compressive; when it would pull, that step's image forces (and their viscous power) are
//! taken back and it lets go until a particle's deformed cell face reaches it again. `wall.stiffness` reports
//! factor·2(K + 4G/3)·A/s per first-layer particle (s its cell size: dx on a lattice,
//! V_i^(1/3) on an irregular set; A = s^(d−1)).
//!
//! **Rough platens \[reconstructed\]**: a wall with friction μ > 0 (`platen_friction`) also
//! holds the tangential velocity of its first particle layer at zero (full stick, like the
//! end nodes of a finite-element model with rough platens; the Coulomb limit is not
//! enforced); its normal direction stays with the images. Measured on an elastic 8³ cube
//! (tests/elastic.rs): the ends stay put laterally, mid-height bulges 2.7% more than with
//! frictionless platens, and the apparent modulus rises 5.7% (end constraint).
//!
//! **Penalty wall** (`GpdBoundaryConfig::Penalty`): F = k δ on particles whose half cell
//! overlaps the wall, δ = s_i/2 − distance, k = factor·E_i·s_i^(d−1)/(s_i/2), the spring
//! standing for the half cell of material. The mirror wall is the default because the SPH
//! particle already carries that half cell's energy and the near-wall particles have a
//! one-sided support, so the penalty wall is too stiff (measured in docs/validation.md).
//!
//! **Grips**: the force of a grip is the sum of the forces on its particles, after the walls.

use super::images::{face_gap, unpack, NONE};
use super::{GpdSolver, WallFace};
use saxum_core::Boundary;

impl GpdSolver {
    /// Rough platens \[reconstructed\]: a wall with friction μ > 0 that is in contact holds
    /// the particles of its first layer (cell face within s_i/2 of the wall, s_i the cell
    /// size, as for the contact test) without tangential velocity, like the end nodes of a finite-element
    /// model with rough platens; the normal direction stays with the mirror images. The
    /// Coulomb limit μσ_n is not enforced (full stick), and the work of the holding forces
    /// is not in the energy account. Frictionless walls (μ = 0) are untouched.
    pub(super) fn hold_rough_ends(&mut self, b: &Boundary) {
        if !b.walls.iter().any(|w| w.friction > 0.0 && w.active) {
            return;
        }
        let p = &mut self.st.particles;
        let mat = &self.st.mat;
        let cells = self.irr.as_ref().map(|g| &g.cell);
        let dx = self.st.dx;
        for (k, w) in b.walls.iter().enumerate() {
            if !(w.active && w.friction > 0.0 && self.gon.get(k).copied().unwrap_or(false)) {
                continue;
            }
            let ax = w.axis;
            for i in 0..p.len() {
                let half = 0.5 * cells.map_or(dx, |c| c[i]);
                if face_gap(&p.pos[i], &mat[i].stretch, w, half) <= half {
                    for c in 0..3 {
                        if c != ax {
                            p.vel[i][c] = 0.0;
                        }
                    }
                }
            }
        }
    }

    pub(super) fn walls_and_grips(&mut self, b: &mut Boundary) {
        b.clear_measurements();
        let p = &mut self.st.particles;
        let cells = self.irr.as_ref().map(|g| &g.cell);
        let (dx, dim) = (self.st.dx, self.st.dim as i32);
        // Half cell and face area of particle i.
        let cell = |i: usize| {
            let s = cells.map_or(dx, |c| c[i]);
            (0.5 * s, s.powi(dim - 1))
        };
        let mut contacts = 0;
        // The load factor of a wall (`consistency.rs`; 1 with the symmetric form).
        let kappas = self.q0.as_ref().map(|r| &r.kappa);
        let kappa = |k: usize| kappas.and_then(|c| c.get(k).copied()).unwrap_or(1.0);
        if self.wall_face == WallFace::Mirror {
            for (k, &(i, j, code)) in self.gpair.iter().enumerate() {
                let code = unpack(code);
                let single = code.iter().filter(|&&c| c != NONE).count() == 1;
                for (ax, &slot) in code.iter().enumerate() {
                    if slot == NONE {
                        continue;
                    }
                    let wall = &mut b.walls[slot as usize];
                    wall.force[ax] -= self.gforce[k][ax] * kappa(slot as usize);
                    let i = i as usize;
                    let (half, area) = cell(i);
                    if single
                        && i == j as usize
                        && wall.sign() * (p.pos[i][ax] - wall.pos) < 2.0 * half
                    {
                        let pr = &self.st.props[i];
                        wall.stiffness +=
                            self.wall_factor * 2.0 * (pr.bulk + 4.0 * pr.shear / 3.0) * area
                                / (2.0 * half);
                        wall.contacts += 1;
                        contacts += 1;
                    }
                }
            }
            // Compression only: a wall whose load would pull lets go (this step's image
            // forces are taken back).
            for (k, wall) in b.walls.iter_mut().enumerate() {
                if self.gon.get(k) == Some(&true) && wall.normal_load() < 0.0 {
                    self.gon[k] = false;
                    for (q, &(i, _, code)) in self.gpair.iter().enumerate() {
                        if unpack(code).contains(&(k as u8)) {
                            p.force[i as usize] -= self.gforce[q];
                            if let Some(pw) = self.gpower.get_mut(q) {
                                *pw = 0.0;
                            }
                        }
                    }
                    wall.clear_measurements();
                }
            }
        }
        for w in b
            .walls
            .iter_mut()
            .filter(|w| w.active && self.wall_face != WallFace::Mirror)
        {
            let (ax, sg) = (w.axis, w.sign());
            for i in 0..p.len() {
                let pr = &self.st.props[i];
                let (half, area) = cell(i);
                let k = self.wall_factor * pr.young * area / half;
                let d = sg * (p.pos[i][ax] - w.pos);
                if d > 2.0 * half {
                    continue;
                }
                let overlap = half - d;
                if overlap > 0.0 {
                    let f = k * overlap * sg;
                    p.force[i][ax] += f;
                    w.force[ax] -= f;
                    w.stiffness += k;
                    w.contacts += 1;
                    contacts += 1;
                }
            }
        }
        self.wall_contacts = contacts;
        b.measure_grips(p);
    }
}
