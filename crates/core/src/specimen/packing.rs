//! Dense random polydisperse sphere packing compacted against the boundaries
//! of a box or cylinder by radius growth (the soft-sphere "jamming" protocol of
//! O'Hern et al., Phys. Rev. E 68, 011306 (2003), in the spirit of Yade's
//! radius-growth compaction between frictionless walls).
//!
//! Algorithm (bit-for-bit deterministic for a seed, whatever the number of
//! rayon threads):
//! 1. Relative radii are drawn uniform in `[1, ratio]` and centres uniform
//!    inside the shape (ChaCha8 seeded by `seed`); a common scale `s` makes
//!    the solid fraction 0.3. Spheres are then renumbered in Morton (Z-order)
//!    order of their centres for memory locality; the output keeps the drawn
//!    order.
//! 2. At a fixed `s`, positions are relaxed by minimising the harmonic
//!    overlap energy `sum ½ δ²` of sphere–sphere and sphere–wall overlaps with
//!    FIRE (Bitzek et al., PRL 97, 170201 (2006); FIRE 2.0 ordering), unit mass
//!    and stiffness. Walls (box faces, cylinder mantle and caps) are smooth and
//!    frictionless. The relaxation succeeds when the largest overlap is below
//!    `ACCEPT_OVERLAP · Rmin`, and fails when forces balance with larger
//!    overlaps (jammed), the energy stalls, or an iteration cap is hit.
//! 3. `s` is grown geometrically; a failure restores the last successful
//!    state and halves the growth step, until the step is below the minimum
//!    growth. Two over-compression/decompression cycles follow the first
//!    jamming and the densest relaxed state is kept.
//! 4. Finally centres are projected inside the shape and all radii are shrunk
//!    by the smallest common factor that brings every pair overlap below
//!    `FINAL_OVERLAP · Rmin`.
//!
//! Steps 2–3 are the `Growth` protocol ([`Compaction`]). The `Pressure`
//! protocol replaces them by one FIRE run in which the scale changes every
//! iteration, `s ← s (1 + g)`, `g = G_MAX · clamp(1 − d/τ, −1, 1)`, steering
//! the overlap measure `d = √(2E/N) / Rmin` (E the overlap energy) to a target
//! τ, the way a stress-controlled radius growth steers the pressure. A target
//! is held until the state is quasi-static at it (`|d/τ − 1| < 0.2` and the
//! r.m.s. force below `F_TOL · τ · Rmin`) or for `STAGE_ITER` iterations; the
//! targets are τ₀ once (compression from the dilute start), then
//! `PRESSURE_CYCLES` times τ_high (an over-compression that rearranges the
//! jammed structure) followed by τ₀, τ₀/2, … down to τ_min. The densest
//! quasi-static state whose largest overlap is below `ACCEPT_OVERLAP · Rmin`
//! is kept. Jamming is approached at a controlled rate instead of by
//! bisection, so no iteration is spent on relaxations that fail.
//!
//! Overlaps are found through a Verlet neighbour list (CSR, both directions
//! of every pair; cut-off `s (ri + rj) + skin`) built on a cell grid in
//! parallel, rebuilt when the displacement and growth since the last build
//! could exceed the skin. Each FIRE step is two parallel passes over fixed
//! chunks of `CHUNK` spheres: a force pass that gathers each sphere's force
//! from its neighbours (each sphere writes only its own force) and also sums
//! the energy, power `F·v`, `|F|²`, `|v|²` and the largest overlap; and a
//! fused velocity/position update. Per-chunk sums are combined sequentially in
//! chunk order, so no float reduction depends on the thread count.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::grid::CellGrid;
use super::{Compaction, Shape, Specimen, SpecimenError, Vec3};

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
const FIRST_MIN_GROWTH: f64 = 2e-3;
/// Growth after over-compression stops when its step falls below this.
const MIN_GROWTH: f64 = 2e-4;
/// FIRE iteration cap per relaxation.
const MAX_ITER: usize = 1200;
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
/// Spheres per parallel work item; fixed, so every float reduction has the
/// same order whatever the number of threads.
const CHUNK: usize = 256;

/// `Pressure`: largest relative growth of the scale per iteration.
const G_MAX: f64 = 2e-4;
/// `Pressure`: target overlap measure of the compression and of each descent's start.
const TAU_START: f64 = 4e-3;
/// `Pressure`: target of the over-compressions.
const TAU_HIGH: f64 = 0.3;
/// `Pressure`: the lowest target of a descent.
const TAU_MIN: f64 = 5e-4;
/// `Pressure`: ratio of successive targets of a descent.
const TAU_DEC: f64 = 0.5;
/// `Pressure`: over-compression cycles.
const PRESSURE_CYCLES: usize = 3;
/// `Pressure`: iterations after which a target is left even if not reached.
const STAGE_ITER: usize = 2000;
/// `Pressure`: quasi-static when the r.m.s. force is below this fraction of τ·Rmin.
const F_TOL: f64 = 0.1;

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
    /// Verlet list in CSR form: the neighbours of `i` (both directions) are
    /// `nbr[nbr_start[i]..nbr_start[i + 1]]`.
    nbr_start: Vec<usize>,
    nbr: Vec<u32>,
    build_pos: Vec<Vec3>,
    build_s: f64,
    skin: f64,
    /// Largest squared displacement since the last list build.
    max_disp2: f64,
    grid: CellGrid,
    iterations: usize,
}

/// Per-iteration sums of the force pass (reduced chunk by chunk in order).
#[derive(Clone, Copy, Default)]
struct ForceStats {
    max_ov: f64,
    energy: f64,
    /// FIRE power `F·v`.
    power: f64,
    f2: f64,
    fmax2: f64,
    v2: f64,
}

impl ForceStats {
    fn merge(mut self, o: &ForceStats) -> ForceStats {
        self.max_ov = self.max_ov.max(o.max_ov);
        self.energy += o.energy;
        self.power += o.power;
        self.f2 += o.f2;
        self.fmax2 = self.fmax2.max(o.fmax2);
        self.v2 += o.v2;
        self
    }
}

pub(crate) fn pack(
    shape: &Shape,
    count: usize,
    ratio: f64,
    compaction: Compaction,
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
    // Work in Morton order of the initial centres (spheres move little during
    // compaction, so neighbours stay close in memory); undone at the end.
    let order = morton_order(&pos);
    let pos: Vec<Vec3> = order.iter().map(|&i| pos[i]).collect();
    let rel_sorted: Vec<f64> = order.iter().map(|&i| rel[i]).collect();
    let mut p = Packer {
        walls,
        rel: rel_sorted,
        rel_min,
        rel_max,
        s,
        s_cap,
        vel: vec![Vec3::zeros(); count],
        force: vec![Vec3::zeros(); count],
        build_pos: pos.clone(),
        pos,
        nbr_start: vec![0; count + 1],
        nbr: Vec::new(),
        build_s: 0.0,
        skin: 0.0,
        max_disp2: f64::INFINITY,
        grid: CellGrid::default(),
        iterations: 0,
    };
    match compaction {
        Compaction::Pressure => p.compact_pressure(),
        Compaction::Growth | Compaction::Auto => p.compact(),
    }
    p.finish();
    let mut centers = vec![Vec3::zeros(); count];
    let mut radii = vec![0.0; count];
    for (k, &i) in order.iter().enumerate() {
        centers[i] = p.pos[k];
        radii[i] = rel[i] * p.s;
    }
    Ok(Specimen::new(centers, radii, Some(*shape), None))
}

/// Indices of `pos` sorted by the Morton (Z-order) key of their position in
/// a 1024³ grid over the bounding box (ties by index).
fn morton_order(pos: &[Vec3]) -> Vec<usize> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in pos {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let spread = |mut x: u64| {
        // Spreads the low 10 bits of x to every third bit.
        x &= 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let mut keys: Vec<(u64, usize)> = pos
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut key = 0u64;
            for k in 0..3 {
                let ext = hi[k] - lo[k];
                let q = if ext > 0.0 && ext.is_finite() {
                    ((p[k] - lo[k]) / ext * 1023.0).clamp(0.0, 1023.0) as u64
                } else {
                    0
                };
                key |= spread(q) << k;
            }
            (key, i)
        })
        .collect();
    keys.sort_unstable();
    keys.into_iter().map(|(_, i)| i).collect()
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

    /// The `Pressure` protocol (module docs): continuous growth steered to a
    /// sequence of target overlaps; leaves the densest accepted state.
    fn compact_pressure(&mut self) {
        let n = self.pos.len() as f64;
        let descent: Vec<f64> = std::iter::successors(Some(TAU_START), |t| Some(t * TAU_DEC))
            .take_while(|&t| t >= TAU_MIN)
            .collect();
        let targets: Vec<f64> = std::iter::once(TAU_START)
            .chain(
                (0..PRESSURE_CYCLES)
                    .flat_map(|_| std::iter::once(TAU_HIGH).chain(descent.iter().copied())),
            )
            .collect();
        let mut fire = Fire::new();
        for v in self.vel.iter_mut() {
            *v = Vec3::zeros();
        }
        self.build_list();
        // The densest accepted state: its positions (one buffer, overwritten) and scale.
        let mut best_pos = vec![Vec3::zeros(); self.pos.len()];
        let mut best_s: Option<f64> = None;
        let mut stage = 0;
        let mut stage_iter = 0;
        while stage < targets.len() && self.iterations < MAX_TOTAL_ITER {
            let tau = targets[stage];
            self.iterations += 1;
            stage_iter += 1;
            let st = self.compute_forces();
            let rmin = self.rmin_abs();
            let d = (2.0 * st.energy / n).sqrt() / rmin;
            let quiet = (st.f2 / n).sqrt() < F_TOL * tau * rmin;
            if quiet && st.max_ov <= ACCEPT_OVERLAP * rmin && best_s.is_none_or(|b| self.s > b) {
                best_pos.copy_from_slice(&self.pos);
                best_s = Some(self.s);
            }
            if (quiet && (d / tau - 1.0).abs() < 0.2) || stage_iter >= STAGE_ITER {
                stage += 1;
                stage_iter = 0;
            }
            let g = G_MAX * (1.0 - d / tau).clamp(-1.0, 1.0);
            let (dt, alpha, mix, reset) = fire.step(&st);
            self.fire_update(dt, alpha, mix, reset);
            self.s = (self.s * (1.0 + g)).min(self.s_cap);
            if !self.list_valid() {
                self.build_list();
            }
        }
        if let Some(s) = best_s {
            self.pos.copy_from_slice(&best_pos);
            self.s = s;
        }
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
        for i in 0..self.pos.len() {
            for &j in &self.nbr[self.nbr_start[i]..self.nbr_start[i + 1]] {
                let j = j as usize;
                if j <= i {
                    continue;
                }
                let d = (self.pos[j] - self.pos[i]).norm();
                let sum = self.rel[i] + self.rel[j];
                if self.s * sum - d > allowed * self.s {
                    factor = factor.min(d / ((sum - allowed) * self.s));
                }
            }
        }
        self.s *= factor;
    }

    /// Rebuilds the Verlet list (cut-off `s (ri + rj) + skin`) on the cell
    /// grid, in parallel over fixed chunks of spheres.
    fn build_list(&mut self) {
        self.skin = SKIN * self.rmin_abs();
        let cut_max = 2.0 * self.rel_max * self.s + self.skin;
        self.grid.build(&self.pos, cut_max);
        let (pos, rel, s, skin, grid) = (&self.pos, &self.rel, self.s, self.skin, &self.grid);
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..pos.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(pos.len());
                let mut counts = Vec::with_capacity(range.len());
                let mut list = Vec::with_capacity(range.len() * 16);
                for i in range {
                    let (pi, ri) = (pos[i], rel[i]);
                    let before = list.len();
                    grid.for_each_near(&pi, |j| {
                        let cut = s * (ri + rel[j]) + skin;
                        if j != i && (pos[j] - pi).norm_squared() <= cut * cut {
                            list.push(j as u32);
                        }
                    });
                    counts.push((list.len() - before) as u32);
                }
                (counts, list)
            })
            .collect();
        self.nbr.clear();
        let mut k = 0;
        self.nbr_start[0] = 0;
        for (counts, list) in &chunks {
            for &n in counts {
                self.nbr_start[k + 1] = self.nbr_start[k] + n as usize;
                k += 1;
            }
            self.nbr.extend_from_slice(list);
        }
        self.build_pos.copy_from_slice(&self.pos);
        self.build_s = self.s;
        self.max_disp2 = 0.0;
    }

    fn list_valid(&self) -> bool {
        let grow = (self.s - self.build_s).max(0.0) * 2.0 * self.rel_max;
        2.0 * self.max_disp2.sqrt() + grow < self.skin
    }

    /// Recomputes the largest displacement since the last list build (after
    /// positions were restored).
    fn update_disp(&mut self) {
        self.max_disp2 = self
            .pos
            .iter()
            .zip(&self.build_pos)
            .map(|(p, q)| (p - q).norm_squared())
            .fold(0.0, f64::max);
    }

    /// Computes the forces by gathering over each sphere's neighbours (in
    /// parallel; each sphere writes only its own force) together with the
    /// FIRE sums, reduced chunk by chunk in a fixed order.
    fn compute_forces(&mut self) -> ForceStats {
        let (pos, rel, vel, s, walls) = (&self.pos, &self.rel, &self.vel, self.s, &self.walls);
        let (nbr_start, nbr) = (&self.nbr_start, &self.nbr);
        let stats: Vec<ForceStats> = self
            .force
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, fs)| {
                let mut st = ForceStats::default();
                let mut max_ov = 0.0f64;
                let mut energy = 0.0;
                for (k, f) in fs.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let (pi, ri) = (pos[i], rel[i]);
                    let mut fi = Vec3::zeros();
                    for &j in &nbr[nbr_start[i]..nbr_start[i + 1]] {
                        let j = j as usize;
                        let d = pi - pos[j];
                        let rs = s * (ri + rel[j]);
                        // Branch-free: listed pairs touch or not at random.
                        let dist = d.norm_squared().sqrt();
                        let ov = (rs - dist).max(0.0);
                        max_ov = max_ov.max(ov);
                        // Each pair is visited from both sides.
                        energy += 0.5 * ov * ov;
                        if dist > 1e-12 * rs {
                            fi += d * (ov / dist);
                        } else if i < j {
                            fi[0] -= ov;
                        } else {
                            fi[0] += ov;
                        }
                    }
                    let (ov, e) = wall_force(walls, &pi, ri * s, &mut fi);
                    max_ov = max_ov.max(ov);
                    energy += e;
                    *f = fi;
                    let v = vel[i];
                    st.power += v.dot(&fi);
                    let ff = fi.norm_squared();
                    st.f2 += ff;
                    st.fmax2 = st.fmax2.max(ff);
                    st.v2 += v.norm_squared();
                }
                st.max_ov = max_ov;
                st.energy = 0.5 * energy;
                st
            })
            .collect();
        stats.iter().fold(ForceStats::default(), |a, b| a.merge(b))
    }

    /// One fused FIRE velocity/position update (`reset`: the power was not
    /// positive, so step back half a step and zero the velocities first).
    fn fire_update(&mut self, dt: f64, alpha: f64, mix: f64, reset: bool) {
        let disp: Vec<f64> = self
            .pos
            .par_chunks_mut(CHUNK)
            .zip(self.vel.par_chunks_mut(CHUNK))
            .zip(self.force.par_chunks(CHUNK))
            .zip(self.build_pos.par_chunks(CHUNK))
            .map(|(((xs, vs), fs), bs)| {
                let mut m = 0.0f64;
                for (((x, v), f), b) in xs.iter_mut().zip(vs.iter_mut()).zip(fs).zip(bs) {
                    let mut vn = if reset {
                        *x -= *v * (0.5 * dt);
                        f * dt
                    } else {
                        *v + f * dt
                    };
                    vn = vn * (1.0 - alpha) + f * mix;
                    *x += vn * dt;
                    *v = vn;
                    m = m.max((*x - b).norm_squared());
                }
                m
            })
            .collect();
        self.max_disp2 = disp.iter().copied().fold(self.max_disp2, f64::max);
    }

    /// FIRE relaxation at the current scale.
    fn relax(&mut self) -> Outcome {
        self.relax_capped(MAX_ITER)
    }

    /// FIRE relaxation with an iteration cap.
    fn relax_capped(&mut self, max_iter: usize) -> Outcome {
        let mut fire = Fire::new();
        for v in self.vel.iter_mut() {
            *v = Vec3::zeros();
        }
        self.update_disp();
        if !self.list_valid() {
            self.build_list();
        }
        let accept = ACCEPT_OVERLAP * self.rmin_abs();
        let stall = 1e-3 * accept;
        let mut checkpoints = [f64::INFINITY; 2];
        for it in 0..max_iter {
            self.iterations += 1;
            let st = self.compute_forces();
            if st.max_ov <= accept {
                return Outcome::Relaxed;
            }
            if it % STALL_WINDOW == 0 {
                if st.energy > STALL_RATIO * checkpoints[0] {
                    return Outcome::Jammed;
                }
                checkpoints = [checkpoints[1], st.energy];
            }
            if st.fmax2 < stall * stall {
                return Outcome::Jammed;
            }
            let (dt, alpha, mix, reset) = fire.step(&st);
            self.fire_update(dt, alpha, mix, reset);
            if !self.list_valid() {
                self.build_list();
            }
        }
        Outcome::Jammed
    }
}

/// The FIRE 2.0 step control (Guénolé et al., Comput. Mater. Sci. 175, 109584
/// (2020)): time step and mixing from the power of the last force pass.
struct Fire {
    dt: f64,
    alpha: f64,
    n_pos: usize,
}

impl Fire {
    const N_MIN: usize = 5;
    const F_INC: f64 = 1.1;
    const F_DEC: f64 = 0.5;
    const ALPHA0: f64 = 0.1;
    const F_ALPHA: f64 = 0.99;
    const DT_MAX: f64 = 0.25;

    fn new() -> Fire {
        Fire {
            dt: 0.05,
            alpha: Self::ALPHA0,
            n_pos: 0,
        }
    }

    /// `(dt, alpha, mix, reset)` of the next update from the sums `st` of the
    /// force pass; `reset` when the power was not positive.
    fn step(&mut self, st: &ForceStats) -> (f64, f64, f64, bool) {
        let reset = !(st.power > 0.0);
        if reset {
            self.n_pos = 0;
            self.dt *= Self::F_DEC;
            self.alpha = Self::ALPHA0;
        } else {
            self.n_pos += 1;
            if self.n_pos > Self::N_MIN {
                self.dt = (self.dt * Self::F_INC).min(Self::DT_MAX);
                self.alpha *= Self::F_ALPHA;
            }
        }
        let dt = self.dt;
        // |v + F dt|² summed, from the sums of the force pass.
        let v2 = if reset {
            dt * dt * st.f2
        } else {
            (st.v2 + 2.0 * dt * st.power + dt * dt * st.f2).max(0.0)
        };
        let mix = if st.f2 > 0.0 {
            self.alpha * (v2 / st.f2).sqrt()
        } else {
            0.0
        };
        (dt, self.alpha, mix, reset)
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
