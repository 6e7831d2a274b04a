//! Bond creation at setup (seed 001, eq. 1; Scholtès & Donzé 2013, §2.1).
//!
//! Every pair of spheres with `D_eq ≤ γ_int·(R_x + R_y)` is bonded, `D_eq` being the initial
//! centre distance, so every bond is stress-free in the initial state. γ_int is either given
//! ([`Interaction::Range`]) or solved so that the mean coordination `N = 2·bonds/particles`
//! reaches a target ([`Interaction::Coordination`]): the candidate pairs are found once with a
//! k-d tree ([`saxum_core::kdtree::PointIndex`]) within a generous range, their ratios
//! `ρ_xy = D_xy/(R_x + R_y)` are sorted, and γ is found by bisection on the sorted ratios
//! (the smallest ratio whose prefix holds `⌈N·n/2⌉` pairs). Ties at γ are all bonded, so the
//! reached N can exceed the target by the tie count; both are reported. If the range is too
//! small the search range doubles, up to γ = 3 (the scene validation bound).
//!
//! **Ties within round-off**: a ratio counts as ≤ γ when `ρ ≤ γ·(1 + RATIO_TIE)`
//! ([`RATIO_TIE`] = 1e-9). On a regular lattice (equal spheres, radius = spacing/2) the
//! neighbours sit at exactly γ = 1 (or √2, √3, ...) but their computed distances differ by a
//! few ulps, so without the tolerance `Range(1.0)` bonded an arbitrary subset of the touching
//! neighbours (576 of the 1,344 face pairs of an 8³ simple-cubic lattice) and a coordination
//! target split the tied shell. On a random packing a ratio within 1e-9 of γ does not occur
//! in practice.

use crate::config::Interaction;
use crate::DemError;
use rayon::prelude::*;
use saxum_core::kdtree::PointIndex;
use saxum_core::Vec3;

/// Largest interaction range searched when solving for a coordination.
pub const GAMMA_MAX: f64 = 3.0;

/// Relative tolerance of the ratio test `D/(R_x + R_y) ≤ γ` (ties within round-off).
pub const RATIO_TIE: f64 = 1e-9;

/// Result of bond detection: pairs `(a, b)` with `a < b`, sorted by `(a, b)`.
#[derive(Debug, Clone)]
pub struct BondSet {
    /// Bonded pairs (slot indices), `a < b`, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Interaction range used.
    pub gamma: f64,
    /// Mean coordination reached, 2·bonds/particles.
    pub coordination: f64,
}

/// All pairs `i < j` with `D ≤ γ(1 + RATIO_TIE)(R_i + R_j)`, as `(ratio, i, j)`, in `(i, j)`
/// order.
pub fn candidate_pairs(
    index: &PointIndex,
    pos: &[Vec3],
    radius: &[f64],
    gamma: f64,
) -> Vec<(f64, u32, u32)> {
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let rows: Vec<Vec<(f64, u32, u32)>> = (0..pos.len())
        .into_par_iter()
        .map(|i| {
            let mut row = Vec::new();
            let lim = gamma * (1.0 + RATIO_TIE);
            for j in index.within(&pos[i], lim * (radius[i] + rmax)) {
                if j <= i {
                    continue;
                }
                let ratio = (pos[j] - pos[i]).norm() / (radius[i] + radius[j]);
                if ratio <= lim {
                    row.push((ratio, i as u32, j as u32));
                }
            }
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// Detects the bonds of a packing under `rule`.
pub fn detect_bonds(pos: &[Vec3], radius: &[f64], rule: Interaction) -> Result<BondSet, DemError> {
    let n = pos.len();
    let index = PointIndex::new(pos);
    let coord = |b: usize| {
        if n == 0 {
            0.0
        } else {
            2.0 * b as f64 / n as f64
        }
    };
    match rule {
        Interaction::Range(gamma) => {
            let c = candidate_pairs(&index, pos, radius, gamma);
            let pairs: Vec<(u32, u32)> = c.iter().map(|&(_, i, j)| (i, j)).collect();
            Ok(BondSet {
                coordination: coord(pairs.len()),
                pairs,
                gamma,
            })
        }
        Interaction::Coordination(target) => {
            let want = ((target * n as f64) / 2.0).ceil() as usize;
            let mut range = 1.5f64;
            loop {
                let mut c = candidate_pairs(&index, pos, radius, range);
                if c.len() >= want || range >= GAMMA_MAX {
                    if c.len() < want {
                        return Err(DemError::CoordinationUnreachable {
                            target,
                            reached: coord(c.len()),
                            gamma_max: range,
                        });
                    }
                    c.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
                    let gamma = if want == 0 {
                        c.first().map_or(1.0, |p| p.0.min(1.0)) * 0.5
                    } else {
                        bisect_gamma(&c, want)
                    };
                    let mut pairs: Vec<(u32, u32)> = c
                        .iter()
                        .take_while(|p| p.0 <= gamma * (1.0 + RATIO_TIE))
                        .map(|&(_, i, j)| (i, j))
                        .collect();
                    pairs.sort_unstable();
                    return Ok(BondSet {
                        coordination: coord(pairs.len()),
                        pairs,
                        gamma,
                    });
                }
                range = (range * 1.5).min(GAMMA_MAX);
            }
        }
    }
}

/// Smallest γ among the sorted ratios such that at least `want` ratios are `≤ γ`, by
/// bisection on the interval `[ratio_min, ratio_max]` with the prefix count as the test;
/// the answer snaps to a ratio, so the bond set is exactly the prefix.
fn bisect_gamma(sorted: &[(f64, u32, u32)], want: usize) -> f64 {
    let count = |g: f64| sorted.partition_point(|p| p.0 <= g);
    let (mut lo, mut hi) = (0usize, sorted.len() - 1);
    // Invariant: count(sorted[hi].0) >= want; find the smallest such index.
    while lo < hi {
        let mid = (lo + hi) / 2;
        if count(sorted[mid].0) >= want {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    sorted[hi].0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cubic(n: usize, a: f64) -> (Vec<Vec3>, Vec<f64>) {
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    p.push(Vec3::new(i as f64, j as f64, k as f64) * a);
                }
            }
        }
        let r = vec![0.5 * a; p.len()];
        (p, r)
    }

    #[test]
    fn range_one_on_cubic_lattice_bonds_faces() {
        let (p, r) = cubic(4, 1.0);
        let b = detect_bonds(&p, &r, Interaction::Range(1.0 + 1e-9)).unwrap();
        // 3·n²·(n−1) face neighbours.
        assert_eq!(b.pairs.len(), 3 * 16 * 3);
    }

    #[test]
    fn coordination_target_is_reached() {
        let (mut p, r) = cubic(6, 1.0);
        for (k, x) in p.iter_mut().enumerate() {
            let j = |m: u64| saxum_core::rng::unit(3, 1, k as u64, m) - 0.5;
            *x += Vec3::new(j(0), j(1), j(2)) * 0.1;
        }
        let b = detect_bonds(&p, &r, Interaction::Coordination(8.0)).unwrap();
        assert!(b.coordination >= 8.0 && b.coordination < 8.0 + 2.0 / 216.0 + 1e-12);
        let direct = detect_bonds(&p, &r, Interaction::Range(b.gamma)).unwrap();
        assert_eq!(direct.pairs, b.pairs);
        assert!(b.gamma > 1.0);
    }
}
