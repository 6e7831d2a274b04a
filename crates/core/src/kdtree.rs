//! One-off spatial queries (setup, bond detection, analysis) on a kiddo k-d tree.
//!
//! The tree is immutable: build it once from a snapshot of positions, query it many times.
//! Items are the indices of the points in the slice the tree was built from.
//!
//! kiddo's immutable tree cannot split a bucket whose points all share one coordinate (a
//! regular lattice), so the tree is built on points displaced by a tiny deterministic jitter
//! (1e-9 of the extent); queries widen their radius by the jitter bound and then filter on the
//! exact positions, so answers are exact.

use crate::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// A static k-d tree over a set of points.
pub struct PointIndex {
    tree: ImmutableKdTree<f64, 3>,
    points: Vec<Vec3>,
    jitter: f64,
}

impl PointIndex {
    /// Builds the tree from `points`.
    pub fn new(points: &[Vec3]) -> Self {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let extent = if points.is_empty() {
            1.0
        } else {
            (hi - lo).amax().max(f64::MIN_POSITIVE)
        };
        let jitter = 1e-9 * extent;
        let pts: Vec<[f64; 3]> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let j = |k: u64| (crate::rng::unit(0, 0x6b64, i as u64, k) - 0.5) * jitter;
                [p.x + j(0), p.y + j(1), p.z + j(2)]
            })
            .collect();
        PointIndex {
            tree: ImmutableKdTree::new_from_slice(&pts),
            points: points.to_vec(),
            jitter,
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Indices of the points within distance `radius` (inclusive) of `q`, ascending.
    pub fn within(&self, q: &Vec3, radius: f64) -> Vec<usize> {
        if self.points.is_empty() {
            return Vec::new();
        }
        let wide = radius + self.jitter;
        let mut v: Vec<usize> = self
            .tree
            .within_unsorted::<SquaredEuclidean>(&[q.x, q.y, q.z], wide * wide)
            .into_iter()
            .map(|n| n.item as usize)
            .filter(|&i| (self.points[i] - q).norm_squared() <= radius * radius)
            .collect();
        v.sort_unstable();
        v
    }

    /// Index of and distance to the nearest point, or None for an empty index.
    pub fn nearest(&self, q: &Vec3) -> Option<(usize, f64)> {
        if self.points.is_empty() {
            return None;
        }
        let n = self.tree.nearest_one::<SquaredEuclidean>(&[q.x, q.y, q.z]);
        // The jittered nearest is within 2·jitter of the true one: settle ties exactly.
        let d0 = (self.points[n.item as usize] - q).norm();
        self.within(q, d0 + 2.0 * self.jitter)
            .into_iter()
            .map(|i| (i, (self.points[i] - q).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn radius_and_nearest_match_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let pts: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(rng.gen(), rng.gen(), rng.gen()))
            .collect();
        let idx = PointIndex::new(&pts);
        for _ in 0..50 {
            let q = Vec3::new(rng.gen(), rng.gen(), rng.gen());
            let r = rng.gen_range(0.01..0.2);
            let brute: Vec<usize> = (0..pts.len())
                .filter(|&i| (pts[i] - q).norm_squared() <= r * r)
                .collect();
            assert_eq!(idx.within(&q, r), brute);
            let (bi, bd) = (0..pts.len())
                .map(|i| (i, (pts[i] - q).norm()))
                .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
                .unwrap();
            let (ni, nd) = idx.nearest(&q).unwrap();
            assert!((nd - bd).abs() < 1e-12);
            assert!(ni == bi || (pts[ni] - q).norm() == bd);
        }
    }

    #[test]
    fn lattice_points_with_shared_coordinates() {
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                for k in 0..20 {
                    pts.push(Vec3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        let idx = PointIndex::new(&pts);
        let got = idx.within(&Vec3::new(5.0, 5.0, 5.0), 1.0);
        assert_eq!(got.len(), 7);
    }
}
