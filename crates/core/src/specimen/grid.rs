//! Uniform cell grid (linked-cell binning) for finding sphere pairs closer than
//! a cut-off in O(N) instead of O(N²).
//!
//! Particles are binned by a counting sort into cells at least as wide as the
//! largest cut-off, so every pair within the cut-off lies in the same or in
//! adjacent cells. Buffers are reused between rebuilds. The enumeration order
//! is fixed (cell by cell, ascending particle index), so results are
//! deterministic. The number of cells is capped (relative to the particle
//! count) so that degenerate inputs (huge extent, tiny spheres) cannot exhaust
//! memory; cells then just grow wider.

use super::Vec3;

/// Reusable cell grid over a set of points.
#[derive(Debug, Default, Clone)]
pub(crate) struct CellGrid {
    lo: Vec3,
    width: [f64; 3],
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c`.
    cell_start: Vec<usize>,
    /// Particle indices sorted by cell.
    items: Vec<u32>,
    /// Cell of each particle.
    cell_of: Vec<usize>,
}

impl CellGrid {
    /// Bins `pos` into cells no narrower than `cell` (metres).
    pub(crate) fn build(&mut self, pos: &[Vec3], cell: f64) {
        let n = pos.len();
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in pos {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if n == 0 {
            lo = Vec3::zeros();
            hi = Vec3::zeros();
        }
        let limit = (8.0 * n as f64).max(1000.0);
        let mut cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            f64::MAX
        };
        let mut dims = [1usize; 3];
        loop {
            let mut prod = 1.0f64;
            for k in 0..3 {
                let ext = hi[k] - lo[k];
                let d = if ext > 0.0 && ext.is_finite() {
                    (ext / cell).floor().clamp(1.0, 1e15)
                } else {
                    1.0
                };
                dims[k] = d as usize;
                prod *= d;
            }
            if prod <= limit {
                break;
            }
            cell *= (prod / limit).cbrt().max(1.01);
        }
        self.lo = lo;
        for k in 0..3 {
            let ext = hi[k] - lo[k];
            self.width[k] = if ext > 0.0 && ext.is_finite() {
                ext / dims[k] as f64
            } else {
                1.0
            };
        }
        self.dims = dims;
        let ncell = dims[0] * dims[1] * dims[2];
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.cell_of.clear();
        self.cell_of.reserve(n);
        for p in pos {
            let c = self.cell_index(p);
            self.cell_of.push(c);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        let mut fill: Vec<usize> = self.cell_start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c]] = i as u32;
            fill[c] += 1;
        }
    }

    fn coords(&self, p: &Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - self.lo[k]) / self.width[k]).floor();
            let f = if f.is_finite() { f } else { 0.0 };
            c[k] = (f.max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    fn cell_index(&self, p: &Vec3) -> usize {
        let c = self.coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Calls `f(j)` for every particle `j` (the one at `p` included) in the
    /// cell of `p` or an adjacent cell, cell by cell in ascending cell order and
    /// ascending index within a cell.
    pub(crate) fn for_each_near(&self, p: &Vec3, mut f: impl FnMut(usize)) {
        let d = self.dims;
        let c = self.coords(p);
        let range = |k: usize| {
            let a = c[k].saturating_sub(1);
            let b = (c[k] + 1).min(d[k] - 1);
            a..=b
        };
        for z in range(2) {
            for y in range(1) {
                let row = (z * d[1] + y) * d[0];
                let (x0, x1) = (c[0].saturating_sub(1), (c[0] + 1).min(d[0] - 1));
                // Adjacent cells along x are contiguous in `items`.
                let (a, b) = (self.cell_start[row + x0], self.cell_start[row + x1 + 1]);
                for &j in &self.items[a..b] {
                    f(j as usize);
                }
            }
        }
    }

    /// Calls `f(i, j)` once for every candidate pair `i < j` in the same or
    /// adjacent cells (a superset of the pairs within the cell width).
    pub(crate) fn for_each_candidate(&self, pos: &[Vec3], mut f: impl FnMut(usize, usize)) {
        let d = self.dims;
        for i in 0..pos.len() {
            let c = self.coords(&pos[i]);
            let range = |k: usize| {
                let a = c[k].saturating_sub(1);
                let b = (c[k] + 1).min(d[k] - 1);
                a..=b
            };
            for z in range(2) {
                for y in range(1) {
                    for x in range(0) {
                        let cell = (z * d[1] + y) * d[0] + x;
                        for &j in &self.items[self.cell_start[cell]..self.cell_start[cell + 1]] {
                            let j = j as usize;
                            if j > i {
                                f(i, j);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Calls `f(i, j, dist)` for every pair `i < j` with `dist <= cutoff(i, j)`,
/// where `cutoff(i, j) <= max_cutoff` for all pairs.
pub(crate) fn for_each_pair_within(
    pos: &[Vec3],
    max_cutoff: f64,
    cutoff: impl Fn(usize, usize) -> f64,
    mut f: impl FnMut(usize, usize, f64),
) {
    let mut grid = CellGrid::default();
    grid.build(pos, max_cutoff);
    grid.for_each_candidate(pos, |i, j| {
        let c = cutoff(i, j);
        let d2 = (pos[j] - pos[i]).norm_squared();
        if d2 <= c * c {
            f(i, j, d2.sqrt());
        }
    });
}
