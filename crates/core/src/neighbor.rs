//! Repeated pair detection: a cell grid with a Verlet skin.
//!
//! Pairs `(i, j)` are listed when `|x_i − x_j| < cutoff(i, j) + skin`, where the cutoff is
//! either `scale·(r_i + r_j)` (sphere contacts: `scale = 1` is geometric touching) or a fixed
//! length (SPH kernel support `2h`). The list stays valid until some particle has moved more
//! than half the skin since the last build (then no pair can have closed the gap unseen), which
//! [`VerletList::update`] checks at the cost of one pass over the positions.
//!
//! The list is stored in compressed-row form (`start`, `nbr`); each row is sorted by slot, so
//! the list — and every loop over it — is the same whatever the number of rayon threads.
//! `half = true` lists each pair once (`j > i`, for pair loops that write both sides);
//! `half = false` lists both directions (for gather loops that write only `i`).

use crate::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Pair cutoff rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Cutoff {
    /// `scale · (r_i + r_j)`.
    RadiusSum(f64),
    /// A fixed distance (m).
    Fixed(f64),
}

/// A Verlet neighbour list over a cell grid.
///
/// Serialised (checkpoints) with its rows and the positions of the last build, so a restored
/// list decides its next rebuild, and lists its neighbours, exactly as the original; the cell
/// grid and the row buffers are scratch of a rebuild and are not serialised.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VerletList {
    /// Cutoff rule.
    pub cutoff: Cutoff,
    /// Verlet skin (m).
    pub skin: f64,
    /// List each pair once (`j > i`) when true, both ways when false.
    pub half: bool,
    /// Row starts: neighbours of `i` are `nbr[start[i]..start[i + 1]]`.
    pub start: Vec<u32>,
    /// Neighbour slots.
    pub nbr: Vec<u32>,
    ref_pos: Vec<Vec3>,
    builds: u64,
    #[serde(skip)]
    cell_start: Vec<u32>,
    #[serde(skip)]
    cell_items: Vec<u32>,
    #[serde(skip)]
    cell_fill: Vec<u32>,
    /// Per-task row buffers of the rebuild (concatenated rows, row lengths), kept between
    /// rebuilds so that a rebuild does not allocate once they have grown.
    #[serde(skip)]
    scratch: Vec<(Vec<u32>, Vec<u32>)>,
}

/// Particles per task of a rebuild (the list does not depend on it).
const ROWS_CHUNK: usize = 512;

/// Particles per task of the displacement check.
const CHECK_LEN: usize = 4096;

impl VerletList {
    /// An empty list; the first [`update`](Self::update) builds it.
    pub fn new(cutoff: Cutoff, skin: f64, half: bool) -> Self {
        VerletList {
            cutoff,
            skin,
            half,
            start: vec![0],
            nbr: Vec::new(),
            ref_pos: Vec::new(),
            builds: 0,
            cell_start: Vec::new(),
            cell_items: Vec::new(),
            cell_fill: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of listed entries (pairs when `half`, directed pairs otherwise).
    pub fn len(&self) -> usize {
        self.nbr.len()
    }

    /// True when no pair is listed.
    pub fn is_empty(&self) -> bool {
        self.nbr.is_empty()
    }

    /// Neighbours of slot `i`.
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.nbr[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Rebuilds when the list is empty, the particle count changed, or some particle moved more
    /// than half the skin since the last build. Returns true when it rebuilt.
    pub fn update(&mut self, pos: &[Vec3], radius: &[f64]) -> bool {
        if self.ref_pos.len() != pos.len() || self.needs_rebuild(pos) {
            self.rebuild(pos, radius);
            true
        } else {
            false
        }
    }

    fn needs_rebuild(&self, pos: &[Vec3]) -> bool {
        let lim2 = 0.25 * self.skin * self.skin;
        pos.par_iter()
            .zip(self.ref_pos.par_iter())
            .with_min_len(CHECK_LEN)
            .any(|(p, q)| (p - q).norm_squared() > lim2)
    }

    #[inline]
    fn pair_cut(&self, ri: f64, rj: f64) -> f64 {
        match self.cutoff {
            Cutoff::RadiusSum(s) => s * (ri + rj) + self.skin,
            Cutoff::Fixed(c) => c + self.skin,
        }
    }

    /// Unconditionally rebuilds the list from the current positions.
    pub fn rebuild(&mut self, pos: &[Vec3], radius: &[f64]) {
        let n = pos.len();
        self.builds += 1;
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        if n == 0 {
            self.start = vec![0];
            self.nbr.clear();
            return;
        }
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let mut cell = self.pair_cut(rmax, rmax).max(1e-300);
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        // Keep the grid no larger than a few cells per particle, even if some fly away.
        let dims = |cell: f64| -> [usize; 3] {
            let mut d = [1usize; 3];
            for k in 0..3 {
                d[k] = (((hi[k] - lo[k]) / cell).floor() as usize + 1).max(1);
            }
            d
        };
        let mut d = dims(cell);
        while (d[0] as f64) * (d[1] as f64) * (d[2] as f64) > 8.0 * n as f64 + 27.0 {
            cell *= 1.5;
            d = dims(cell);
        }
        let cell_of = |p: &Vec3| -> [usize; 3] {
            let mut c = [0usize; 3];
            for k in 0..3 {
                c[k] = (((p[k] - lo[k]) / cell) as usize).min(d[k] - 1);
            }
            c
        };
        let flat = |c: [usize; 3]| (c[2] * d[1] + c[1]) * d[0] + c[0];
        let ncell = d[0] * d[1] * d[2];
        // Counting sort of the slots by cell; within a cell, slots stay ascending.
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for p in pos {
            self.cell_start[flat(cell_of(p)) + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        self.cell_fill.clear();
        self.cell_fill.extend_from_slice(&self.cell_start);
        for (i, p) in pos.iter().enumerate() {
            let c = flat(cell_of(p));
            self.cell_items[self.cell_fill[c] as usize] = i as u32;
            self.cell_fill[c] += 1;
        }
        // Rows in parallel tasks of ROWS_CHUNK particles, each into its own reused buffer,
        // then concatenated in order.
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(n.div_ceil(ROWS_CHUNK), Default::default);
        let this = &*self;
        scratch
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, (row, lens))| {
                row.clear();
                lens.clear();
                for i in c * ROWS_CHUNK..((c + 1) * ROWS_CHUNK).min(n) {
                    let r0 = row.len();
                    let ci = cell_of(&pos[i]);
                    for dz in -1i64..=1 {
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                let c = [ci[0] as i64 + dx, ci[1] as i64 + dy, ci[2] as i64 + dz];
                                if (0..3).any(|k| c[k] < 0 || c[k] >= d[k] as i64) {
                                    continue;
                                }
                                let f = flat([c[0] as usize, c[1] as usize, c[2] as usize]);
                                let items = &this.cell_items
                                    [this.cell_start[f] as usize..this.cell_start[f + 1] as usize];
                                for &j in items {
                                    let j = j as usize;
                                    if j == i || (this.half && j < i) {
                                        continue;
                                    }
                                    let cut = this.pair_cut(radius[i], radius[j]);
                                    if (pos[i] - pos[j]).norm_squared() < cut * cut {
                                        row.push(j as u32);
                                    }
                                }
                            }
                        }
                    }
                    row[r0..].sort_unstable();
                    lens.push((row.len() - r0) as u32);
                }
            });
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        self.nbr.clear();
        for (row, lens) in &scratch {
            self.nbr.extend_from_slice(row);
            for &l in lens {
                let last = *self.start.last().unwrap_or(&0);
                self.start.push(last + l);
            }
        }
        self.scratch = scratch;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_set(n: usize, seed: u64) -> (Vec<Vec3>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let pos = (0..n)
            .map(|_| Vec3::new(rng.gen::<f64>(), 2.0 * rng.gen::<f64>(), rng.gen::<f64>()))
            .collect();
        let rad = (0..n).map(|_| rng.gen_range(0.02..0.04)).collect();
        (pos, rad)
    }

    fn brute(pos: &[Vec3], rad: &[f64], cut: Cutoff, skin: f64, half: bool) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..pos.len() {
            for j in 0..pos.len() {
                if i == j || (half && j < i) {
                    continue;
                }
                let c = match cut {
                    Cutoff::RadiusSum(s) => s * (rad[i] + rad[j]),
                    Cutoff::Fixed(c) => c,
                } + skin;
                if (pos[i] - pos[j]).norm() < c {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn listed(l: &VerletList, n: usize) -> Vec<(u32, u32)> {
        (0..n)
            .flat_map(|i| l.neighbours(i).iter().map(move |&j| (i as u32, j)))
            .collect()
    }

    #[test]
    fn matches_brute_force_on_polydisperse_sets() {
        for (seed, cut, half) in [
            (1, Cutoff::RadiusSum(1.0), true),
            (2, Cutoff::RadiusSum(1.3), false),
            (3, Cutoff::Fixed(0.09), false),
            (4, Cutoff::Fixed(0.05), true),
        ] {
            let (pos, rad) = random_set(1500, seed);
            let mut l = VerletList::new(cut, 0.01, half);
            assert!(l.update(&pos, &rad));
            assert_eq!(listed(&l, pos.len()), brute(&pos, &rad, cut, 0.01, half));
        }
    }

    #[test]
    fn rebuilds_only_past_half_skin() {
        let (mut pos, rad) = random_set(400, 7);
        let mut l = VerletList::new(Cutoff::RadiusSum(1.0), 0.02, true);
        assert!(l.update(&pos, &rad));
        pos[3].x += 0.0099;
        assert!(!l.update(&pos, &rad), "moved less than skin/2: no rebuild");
        pos[3].x += 0.0002;
        assert!(l.update(&pos, &rad), "moved more than skin/2: rebuild");
        assert_eq!(l.builds(), 2);
    }

    #[test]
    fn list_with_skin_covers_every_touching_pair_until_rebuild() {
        // Move particles randomly by less than skin/2 each: every touching pair must be listed.
        let (mut pos, rad) = random_set(800, 9);
        let skin = 0.01;
        let mut l = VerletList::new(Cutoff::RadiusSum(1.0), skin, true);
        l.update(&pos, &rad);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for p in pos.iter_mut() {
            let dir = Vec3::new(rng.gen(), rng.gen(), rng.gen()) - Vec3::repeat(0.5);
            *p += dir.normalize() * 0.49 * skin;
        }
        assert!(!l.update(&pos, &rad));
        let have = listed(&l, pos.len());
        for pr in brute(&pos, &rad, Cutoff::RadiusSum(1.0), 0.0, true) {
            assert!(have.binary_search(&pr).is_ok(), "pair {pr:?} missing");
        }
    }
}
