//! Dense random polydisperse sphere packing compacted against the boundaries
//! of a box or cylinder by radius growth (the soft-sphere "jamming" protocol of
//! O'Hern et al., Phys. Rev. E 68, 011306 (2003), in the spirit of Yade's
//! radius-growth compaction between frictionless walls).
//!
//! Algorithm (all sequential, so bit-for-bit deterministic for a seed):
//! 1. Relative radii are drawn uniform in `[1, ratio]` and centres uniform
//!    inside the shape (ChaCha8 seeded by `seed`); a common scale `s` makes
//!    the solid fraction 0.3.
//! 2. At a fixed `s`, positions are relaxed by minimising the harmonic
//!    overlap energy `sum ½ δ²` of sphere–sphere and sphere–wall overlaps with
//!    FIRE (Bitzek et al., PRL 97, 170201 (2006); FIRE 2.0 ordering), unit mass
//!    and stiffness. Walls (box faces, cylinder mantle and caps) are smooth and
//!    frictionless. The relaxation succeeds when the largest overlap is below
//!    `ACCEPT_OVERLAP · Rmin`, and fails when forces balance with larger
//!    overlaps (jammed) or an iteration cap is hit.
//! 3. `s` is grown geometrically; a failure restores the last successful
//!    state and halves the growth step, until the step is below `MIN_GROWTH`.
//! 4. Finally centres are projected inside the shape and all radii are shrunk
//!    by the smallest common factor that brings every pair overlap below
//!    `FINAL_OVERLAP · Rmin`.
//!
//! Overlaps are found through a Verlet pair list (cut-off `s (ri + rj) +
//! skin`) built on a cell grid, rebuilt when the displacement and growth since
//! the last build could exceed the skin.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::grid::CellGrid;
use super::{Shape, Specimen, SpecimenError, Vec3};

/// Relaxation succeeds below this largest overlap (fraction of Rmin).
const ACCEPT_OVERLAP: f64 = 0.006;
/// Target largest pair overlap after the final shrink (fraction of Rmin).
const FINAL_OVERLAP: f64 = 0.009;
/// Initial solid fraction.
const INITIAL_FRACTION: f64 = 0.3;
/// Initial relative radius growth per step.
const INITIAL_GROWTH: f64 = 0.02;
/// Largest relative radius growth per step.
const MAX_GROWTH: f64 = 0.03;
/// The first growth stops when its step falls below this.
const FIRST_MIN_GROWTH: f64 = 1e-3;
/// Growth after over-compression stops when its step falls below this.
const MIN_GROWTH: f64 = 2e-4;
/// FIRE iteration cap per relaxation.
const MAX_ITER: usize = 2000;
/// Over-compression/decompression cycles after the first jamming.
const OVERCOMPRESSION_CYCLES: usize = 2;
/// Relative radius over-compression of a cycle.
const OVERCOMPRESSION: f64 = 0.04;
/// FIRE iterations at the over-compressed state.
const OVERCOMPRESSION_ITER: usize = 1000;
/// Total FIRE iteration budget of a compaction.
const MAX_TOTAL_ITER: usize = 60_000;
/// A relaxation is judged jammed when its energy dropped by less than this
/// factor over `STALL_WINDOW` iterations.
const STALL_RATIO: f64 = 0.9;
/// Iterations between energy checkpoints of the stall test.
const STALL_WINDOW: usize = 200;
/// Skin of the Verlet list (fraction of Rmin, relative units).
const SKIN: f64 = 0.4;

/// Geometry of the container in a form convenient for the wall forces.
#[derive(Clone, Copy)]
enum Walls {
    Box([f64; 3]),
    Cylinder {
        radius: f64,
        height: f64,
        axis: usize,
    },
}

enum Outcome {
    Relaxed,
    Jammed,
}

struct Packer {
    walls: Walls,
    rel: Vec<f64>,
    rel_min: f64,
    rel_max: f64,
    s: f64,
    /// Largest scale at which the biggest sphere still fits the shape.
    s_cap: f64,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    force: Vec<Vec3>,
    pairs: Vec<(u32, u32)>,
    build_pos: Vec<Vec3>,
    build_s: f64,
    skin: f64,
    grid: CellGrid,
    iterations: usize,
}

pub(crate) fn pack(
    shape: &Shape,
    count: usize,
    ratio: f64,
    seed: u64,
) -> Result<Specimen, SpecimenError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rel: Vec<f64> = (0..count)
        .map(|_| {
            if ratio > 1.0 {
                rng.gen_range(1.0..=ratio)
            } else {
                1.0
            }
        })
        .collect();
    let rel_min = rel.iter().copied().fold(f64::INFINITY, f64::min);
    let rel_max = rel.iter().copied().fold(0.0, f64::max);
    let sum_r3: f64 = rel.iter().map(|r| r * r * r).sum();
    let volume = shape.volume();
    let mut s = (INITIAL_FRACTION * volume / (4.0 / 3.0 * std::f64::consts::PI * sum_r3)).cbrt();
    // Never start with spheres wider than the container.
    let s_cap = 0.5 * shape.min_dimension() / rel_max * (1.0 - 1e-9);
    s = s.min(0.9 * s_cap);
    let walls = match *shape {
        Shape::Box { size } => Walls::Box(size),
        Shape::Cylinder {
            radius,
            height,
            axis,
        } => Walls::Cylinder {
            radius,
            height,
            axis,
        },
    };
    let pos: Vec<Vec3> = rel
        .iter()
        .map(|&r| random_point(&walls, r * s, &mut rng))
        .collect();
    let mut p = Packer {
        walls,
        rel,
        rel_min,
        rel_max,
        s,
        s_cap,
        vel: vec![Vec3::zeros(); count],
        force: vec![Vec3::zeros(); count],
        build_pos: pos.clone(),
        pos,
        pairs: Vec::new(),
        build_s: 0.0,
        skin: 0.0,
        grid: CellGrid::default(),
        iterations: 0,
    };
    p.compact();
    p.finish();
    let radii: Vec<f64> = p.rel.iter().map(|r| r * p.s).collect();
    Ok(Specimen::new(p.pos, radii, Some(*shape), None))
}

/// Uniform random centre for a sphere of radius `r` fully inside the walls.
fn random_point(walls: &Walls, r: f64, rng: &mut ChaCha8Rng) -> Vec3 {
    let span = |lo: f64, hi: f64, rng: &mut ChaCha8Rng| {
        if hi > lo {
            rng.gen_range(lo..hi)
        } else {
            0.5 * (lo + hi)
        }
    };
    match *walls {
        Walls::Box(size) => Vec3::new(
            span(r, size[0] - r, rng),
            span(r, size[1] - r, rng),
            span(r, size[2] - r, rng),
        ),
        Walls::Cylinder {
            radius,
            height,
            axis,
        } => {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let rr = (radius - r).max(0.0);
            let mut c = Vec3::zeros();
            c[axis] = span(r, height - r, rng);
            loop {
                let a = span(-rr, rr, rng);
                let b = span(-rr, rr, rng);
                if a * a + b * b <= rr * rr {
                    c[u] = radius + a;
                    c[v] = radius + b;
                    return c;
                }
            }
        }
    }
}

impl Packer {
    fn rmin_abs(&self) -> f64 {
        self.rel_min * self.s
    }

    /// Radius growth with relaxation until the packing jams.
    fn compact(&mut self) {
        // Make sure the starting state relaxes (shrink if it does not).
        let mut guard = 0;
        while let Outcome::Jammed = self.relax() {
            self.s *= 0.9;
            guard += 1;
            if guard > 50 {
                break;
            }
        }
        let (mut best_pos, mut best_s) = self.grow(INITIAL_GROWTH, FIRST_MIN_GROWTH);
        for _ in 0..OVERCOMPRESSION_CYCLES {
            // Over-compress and relax (rearranges the jammed structure),
            // then decompress below jamming and grow again.
            self.pos.copy_from_slice(&best_pos);
            self.s = best_s * (1.0 + OVERCOMPRESSION);
            self.relax_capped(OVERCOMPRESSION_ITER);
            self.s = best_s * (1.0 - 0.5 * OVERCOMPRESSION);
            if let Outcome::Jammed = self.relax() {
                continue;
            }
            let (pos, s) = self.grow(0.25 * OVERCOMPRESSION, MIN_GROWTH);
            if s > best_s {
                best_pos = pos;
                best_s = s;
            }
        }
        self.pos.copy_from_slice(&best_pos);
        self.s = best_s;
    }

    /// Grows radii from the current (relaxed) state, restoring the last
    /// relaxed state and halving the step after each failure; returns the
    /// last relaxed state.
    fn grow(&mut self, initial: f64, min_growth: f64) -> (Vec<Vec3>, f64) {
        let mut saved_pos = self.pos.clone();
        let mut saved_s = self.s;
        let mut growth = initial;
        while growth >= min_growth && self.iterations < MAX_TOTAL_ITER {
            self.s = (saved_s * (1.0 + growth)).min(self.s_cap);
            if self.s <= saved_s {
                break;
            }
            let before = self.iterations;
            let out = self.relax();
            let used = self.iterations - before;
            match out {
                Outcome::Relaxed => {
                    saved_pos.copy_from_slice(&self.pos);
                    saved_s = self.s;
                    if used < 300 {
                        growth = (growth * 1.5).min(MAX_GROWTH);
                    }
                }
                Outcome::Jammed => {
                    self.pos.copy_from_slice(&saved_pos);
                    growth *= 0.5;
                }
            }
        }
        self.pos.copy_from_slice(&saved_pos);
        self.s = saved_s;
        (saved_pos, saved_s)
    }

    /// Projects centres inside the shape and shrinks radii until every pair
    /// overlap is at most `FINAL_OVERLAP · Rmin`.
    fn finish(&mut self) {
        self.shrink_to(FINAL_OVERLAP);
    }

    /// Projects centres inside the shape and shrinks all radii by the
    /// largest common factor (<= 1) that brings every pair overlap to at most
    /// `tol · Rmin`.
    fn shrink_to(&mut self, tol: f64) {
        for i in 0..self.pos.len() {
            let r = self.rel[i] * self.s;
            project_inside(&self.walls, &mut self.pos[i], r);
        }
        self.build_list();
        let mut factor = 1.0f64;
        let allowed = tol * self.rel_min;
        for &(i, j) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let d = (self.pos[j] - self.pos[i]).norm();
            let sum = self.rel[i] + self.rel[j];
            if self.s * sum - d > allowed * self.s {
                factor = factor.min(d / ((sum - allowed) * self.s));
            }
        }
        self.s *= factor;
    }

    fn build_list(&mut self) {
        self.skin = SKIN * self.rmin_abs();
        let cut_max = 2.0 * self.rel_max * self.s + self.skin;
        self.grid.build(&self.pos, cut_max);
        self.pairs.clear();
        let (pos, rel, s, skin) = (&self.pos, &self.rel, self.s, self.skin);
        let pairs = &mut self.pairs;
        self.grid.for_each_candidate(pos, |i, j| {
            let c = s * (rel[i] + rel[j]) + skin;
            if (pos[j] - pos[i]).norm_squared() <= c * c {
                pairs.push((i as u32, j as u32));
            }
        });
        self.build_pos.copy_from_slice(&self.pos);
        self.build_s = self.s;
    }

    fn list_valid(&self) -> bool {
        let grow = (self.s - self.build_s).max(0.0) * 2.0 * self.rel_max;
        let mut max_d2 = 0.0f64;
        for (p, q) in self.pos.iter().zip(&self.build_pos) {
            max_d2 = max_d2.max((p - q).norm_squared());
        }
        2.0 * max_d2.sqrt() + grow < self.skin
    }

    /// Computes forces; returns (largest overlap, energy).
    fn compute_forces(&mut self) -> (f64, f64) {
        for f in self.force.iter_mut() {
            *f = Vec3::zeros();
        }
        let s = self.s;
        let mut max_ov = 0.0f64;
        let mut energy = 0.0;
        for &(i, j) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let d = self.pos[j] - self.pos[i];
            let rs = s * (self.rel[i] + self.rel[j]);
            let d2 = d.norm_squared();
            // Branch-free: most listed pairs do not touch.
            let dist = d2.sqrt();
            let ov = (rs - dist).max(0.0);
            max_ov = max_ov.max(ov);
            energy += ov * ov;
            let f = if dist > 1e-12 * rs {
                d * (ov / dist)
            } else {
                Vec3::x() * ov
            };
            self.force[i] -= f;
            self.force[j] += f;
        }
        for i in 0..self.pos.len() {
            let r = self.rel[i] * s;
            let (ov, e) = wall_force(&self.walls, &self.pos[i], r, &mut self.force[i]);
            max_ov = max_ov.max(ov);
            energy += e;
        }
        (max_ov, 0.5 * energy)
    }

    /// FIRE relaxation at the current scale.
    fn relax(&mut self) -> Outcome {
        self.relax_capped(MAX_ITER)
    }

    /// FIRE relaxation with an iteration cap.
    fn relax_capped(&mut self, max_iter: usize) -> Outcome {
        const N_MIN: usize = 5;
        const F_INC: f64 = 1.1;
        const F_DEC: f64 = 0.5;
        const ALPHA0: f64 = 0.1;
        const F_ALPHA: f64 = 0.99;
        const DT_MAX: f64 = 0.25;
        let mut dt = 0.05;
        let mut alpha = ALPHA0;
        let mut n_pos = 0usize;
        for v in self.vel.iter_mut() {
            *v = Vec3::zeros();
        }
        if !self.list_valid() {
            self.build_list();
        }
        let accept = ACCEPT_OVERLAP * self.rmin_abs();
        let stall = 1e-3 * accept;
        let mut checkpoints = [f64::INFINITY; 2];
        for it in 0..max_iter {
            self.iterations += 1;
            let (max_ov, energy) = self.compute_forces();
            if max_ov <= accept {
                return Outcome::Relaxed;
            }
            if it % STALL_WINDOW == 0 {
                if energy > STALL_RATIO * checkpoints[0] {
                    return Outcome::Jammed;
                }
                checkpoints = [checkpoints[1], energy];
            }
            let mut p = 0.0;
            let mut f2 = 0.0;
            let mut fmax2 = 0.0f64;
            for (v, f) in self.vel.iter().zip(&self.force) {
                p += v.dot(f);
                let ff = f.norm_squared();
                f2 += ff;
                fmax2 = fmax2.max(ff);
            }
            if fmax2 < stall * stall {
                return Outcome::Jammed;
            }
            if p > 0.0 {
                n_pos += 1;
                if n_pos > N_MIN {
                    dt = (dt * F_INC).min(DT_MAX);
                    alpha *= F_ALPHA;
                }
            } else {
                n_pos = 0;
                dt *= F_DEC;
                alpha = ALPHA0;
                for (x, v) in self.pos.iter_mut().zip(self.vel.iter_mut()) {
                    *x -= *v * (0.5 * dt);
                    *v = Vec3::zeros();
                }
            }
            let mut v2 = 0.0;
            for (v, f) in self.vel.iter_mut().zip(&self.force) {
                *v += f * dt;
                v2 += v.norm_squared();
            }
            let mix = if f2 > 0.0 {
                alpha * (v2 / f2).sqrt()
            } else {
                0.0
            };
            for ((x, v), f) in self
                .pos
                .iter_mut()
                .zip(self.vel.iter_mut())
                .zip(&self.force)
            {
                *v = *v * (1.0 - alpha) + f * mix;
                *x += *v * dt;
            }
            if !self.list_valid() {
                self.build_list();
            }
        }
        Outcome::Jammed
    }
}

/// Adds the wall force on a sphere (radius `r` at `c`) to `f`; returns the
/// largest wall penetration and the sum of squared penetrations.
fn wall_force(walls: &Walls, c: &Vec3, r: f64, f: &mut Vec3) -> (f64, f64) {
    let mut m = 0.0f64;
    let mut e = 0.0;
    match *walls {
        Walls::Box(size) => {
            for k in 0..3 {
                let lo = r - c[k];
                if lo > 0.0 {
                    f[k] += lo;
                    m = m.max(lo);
                    e += lo * lo;
                }
                let hi = c[k] + r - size[k];
                if hi > 0.0 {
                    f[k] -= hi;
                    m = m.max(hi);
                    e += hi * hi;
                }
            }
        }
        Walls::Cylinder {
            radius,
            height,
            axis,
        } => {
            let lo = r - c[axis];
            if lo > 0.0 {
                f[axis] += lo;
                m = m.max(lo);
                e += lo * lo;
            }
            let hi = c[axis] + r - height;
            if hi > 0.0 {
                f[axis] -= hi;
                m = m.max(hi);
                e += hi * hi;
            }
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let (a, b) = (c[u] - radius, c[v] - radius);
            let rho = a.hypot(b);
            let pen = rho + r - radius;
            if pen > 0.0 && rho > 0.0 {
                f[u] -= pen * a / rho;
                f[v] -= pen * b / rho;
                m = m.max(pen);
                e += pen * pen;
            }
        }
    }
    (m, e)
}

/// Moves a centre so that its sphere of radius `r` lies inside the walls.
fn project_inside(walls: &Walls, c: &mut Vec3, r: f64) {
    let clamp = |x: f64, lo: f64, hi: f64| {
        if hi >= lo {
            x.clamp(lo, hi)
        } else {
            0.5 * (lo + hi)
        }
    };
    match *walls {
        Walls::Box(size) => {
            for k in 0..3 {
                c[k] = clamp(c[k], r, size[k] - r);
            }
        }
        Walls::Cylinder {
            radius,
            height,
            axis,
        } => {
            c[axis] = clamp(c[axis], r, height - r);
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let (a, b) = (c[u] - radius, c[v] - radius);
            let rho = a.hypot(b);
            let lim = (radius - r).max(0.0);
            if rho > lim {
                let k = if rho > 0.0 { lim / rho } else { 0.0 };
                c[u] = radius + a * k;
                c[v] = radius + b * k;
            }
        }
    }
}
