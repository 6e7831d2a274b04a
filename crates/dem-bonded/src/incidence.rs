//! Per-particle sums of the interaction results (pass 2 of the force stage).
//!
//! No physics of its own: particle `i` receives `F_i = Σ_{k: a_k = i} f_k − Σ_{k: b_k = i} f_k`
//! and `T_i = Σ_{a_k = i} l_{a,k}·t_k + Σ_{b_k = i} l_{b,k}·t_k` from the per-interaction
//! results of [`crate::bonds`] (Newton's third law for the forces; `t_k = n_k × F_{s,k}`,
//! each side with its own lever arm). The lists are in CSR form ([`Csr`]): the interactions
//! are sorted by `a`, so a particle's `a` side is a contiguous range of result rows, its `b`
//! side a list of interaction indices.
//!
//! A result row ([`crate::bonds::Row`], one cache line) holds `f` and `l_a` in its first four
//! values and `t` and `l_b` in the last four, so one entry is added with two 4-wide vector
//! loads, a broadcast of the lever arm, a multiply and two adds; the fourth lanes of the sums
//! collect lever arms and are discarded.
//!
//! Each particle's entries have a fixed order (its interactions as `a`, ascending, then as
//! `b`, ascending), so the sum, and therefore the run, does not depend on the thread count.
//! The result is the plain sequential sum in that order, bit for bit (the torque terms
//! `l·t` are rounded products, as if stored, then added).

use crate::bonds::{Row, LA, LB};

/// The per-particle lists of an interaction set in CSR form: particle `i` is `a` of the
/// interactions `a_start[i]..a_start[i + 1]` and `b` of `b_inc[b_start[i]..b_start[i + 1]]`
/// (ascending interaction index).
#[derive(Debug, Clone, Default)]
pub struct Csr {
    /// Offsets of the `a` ranges (`n + 1`).
    pub a_start: Vec<u32>,
    /// Offsets of the `b` lists in `b_inc` (`n + 1`).
    pub b_start: Vec<u32>,
    /// Interactions by their `b` sphere.
    pub b_inc: Vec<u32>,
}

impl Csr {
    /// The lists of the interactions `pairs` (`(a, b)`, sorted by `a`) between `n` particles.
    ///
    /// # Panics
    /// When a sphere index is not below `n` or the pairs are not sorted by `a`.
    pub fn of(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut a_start = vec![0u32; n + 1];
        let mut b_start = vec![0u32; n + 1];
        let mut last = 0;
        for (a, b) in pairs.clone() {
            assert!(a >= last, "interactions not sorted by a");
            last = a;
            a_start[a as usize + 1] += 1;
            b_start[b as usize + 1] += 1;
        }
        for i in 0..n {
            a_start[i + 1] += a_start[i];
            b_start[i + 1] += b_start[i];
        }
        let mut fill = b_start.clone();
        let mut b_inc = vec![0u32; a_start[n] as usize];
        for (k, (_, b)) in pairs.enumerate() {
            b_inc[fill[b as usize] as usize] = k as u32;
            fill[b as usize] += 1;
        }
        Csr {
            a_start,
            b_start,
            b_inc,
        }
    }

    /// Particles.
    pub fn particles(&self) -> usize {
        self.a_start.len().saturating_sub(1)
    }

    /// Entries of particle `i` (as `a` and as `b`).
    pub fn count(&self, i: usize) -> usize {
        (self.a_start[i + 1] - self.a_start[i] + self.b_start[i + 1] - self.b_start[i]) as usize
    }
}

impl Csr {
    /// Adds the results `rows` of particle `i`'s interactions, as `a` (force `+f`, torque
    /// `l_a·t`) then as `b` (`−f`, `l_b·t`), each in ascending order, to the sums `f` and `t`
    /// (components in lanes 0–2; lane 3 is scratch). Torques only when `ROT`.
    ///
    /// # Panics
    /// When `i` is not a particle of the lists or `rows` is shorter than the interactions.
    #[inline(always)]
    pub fn add<const ROT: bool>(&self, i: usize, rows: &[Row], f: &mut [f64; 4], t: &mut [f64; 4]) {
        let a = &rows[self.a_start[i] as usize..self.a_start[i + 1] as usize];
        let b = &self.b_inc[self.b_start[i] as usize..self.b_start[i + 1] as usize];
        imp::<ROT>(a, b, rows, f, t);
    }
}

/// With AVX2 (also on AVX-512 machines): 4-wide sums, each half row one 256-bit load.
#[cfg(any(saxum_avx512, saxum_avx2))]
#[allow(unsafe_code)]
#[inline(always)]
fn imp<const ROT: bool>(a: &[Row], b: &[u32], rows: &[Row], f: &mut [f64; 4], t: &mut [f64; 4]) {
    use std::arch::x86_64::*;
    // SAFETY: AVX2 is enabled (cfg); every pointer comes from a reference to a row (8
    // contiguous f64, loads at offsets 0 and 4) or to `f`, `t` (4 f64); unaligned accesses.
    unsafe {
        let mut sf = _mm256_loadu_pd(f.as_ptr());
        let mut st = _mm256_loadu_pd(t.as_ptr());
        for r in a {
            let p = r.0.as_ptr();
            sf = _mm256_add_pd(sf, _mm256_loadu_pd(p));
            if ROT {
                let l = _mm256_broadcast_sd(&r.0[LA]);
                st = _mm256_add_pd(st, _mm256_mul_pd(_mm256_loadu_pd(p.add(4)), l));
            }
        }
        let sign = _mm256_set1_pd(-0.0);
        for &k in b {
            let r = &rows[k as usize];
            let p = r.0.as_ptr();
            // Exact negation (sign flip), then the add: `s + (−f)`.
            sf = _mm256_add_pd(sf, _mm256_xor_pd(_mm256_loadu_pd(p), sign));
            if ROT {
                let l = _mm256_broadcast_sd(&r.0[LB]);
                st = _mm256_add_pd(st, _mm256_mul_pd(_mm256_loadu_pd(p.add(4)), l));
            }
        }
        _mm256_storeu_pd(f.as_mut_ptr(), sf);
        _mm256_storeu_pd(t.as_mut_ptr(), st);
    }
}

#[cfg(not(any(saxum_avx512, saxum_avx2)))]
use portable as imp;

/// The same sums in plain code: the path without AVX2, and a reference in the tests.
#[cfg_attr(any(saxum_avx512, saxum_avx2), allow(dead_code))]
#[inline(always)]
fn portable<const ROT: bool>(
    a: &[Row],
    b: &[u32],
    rows: &[Row],
    f: &mut [f64; 4],
    t: &mut [f64; 4],
) {
    for r in a {
        let r = &r.0;
        for c in 0..4 {
            f[c] += r[c];
        }
        if ROT {
            for c in 0..4 {
                t[c] += r[4 + c] * r[LA];
            }
        }
    }
    for &k in b {
        let r = &rows[k as usize].0;
        for c in 0..4 {
            f[c] += -r[c];
        }
        if ROT {
            for c in 0..4 {
                t[c] += r[4 + c] * r[LB];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use saxum_core::rng::unit;

    /// Random interactions between `n` particles (sorted by `a`, as the solver stores them),
    /// their CSR lists and random results.
    fn case(n: usize, m: usize) -> (Csr, Vec<Row>) {
        let mut pairs: Vec<(u32, u32)> = (0..m as u64)
            .map(|k| {
                let a = (unit(3, 1, k, 0) * n as f64) as u32;
                let b = (unit(3, 1, k, 1) * n as f64) as u32;
                (a.min(b), a.max(b).max(a.min(b) + 1).min(n as u32 - 1))
            })
            .filter(|&(a, b)| a < b)
            .collect();
        pairs.sort();
        let csr = Csr::of(n, pairs.iter().copied());
        let rows = (0..pairs.len())
            .map(|k| {
                Row(std::array::from_fn(|q| {
                    unit(4, k as u64, q as u64, 0) - 0.5
                }))
            })
            .collect();
        (csr, rows)
    }

    /// The sums component by component, as separate arrays of forces and torques would give
    /// them: per particle, its interactions as `a`, then as `b`.
    fn reference(i: usize, csr: &Csr, o: &[Row]) -> [f64; 6] {
        let (a_start, b_start, b_inc) = (&csr.a_start, &csr.b_start, &csr.b_inc);
        let mut s = [0.0; 6];
        for k in a_start[i] as usize..a_start[i + 1] as usize {
            let r = &o[k].0;
            for c in 0..3 {
                s[c] += r[c];
                s[3 + c] += r[4 + c] * r[LA];
            }
        }
        for &k in &b_inc[b_start[i] as usize..b_start[i + 1] as usize] {
            let r = &o[k as usize].0;
            for c in 0..3 {
                s[c] -= r[c];
                s[3 + c] += r[4 + c] * r[LB];
            }
        }
        s
    }

    /// The vector and the plain sums equal the component-wise sequential sums bit for bit, with and without
    /// torques, for uneven lists and particles without interactions; every interaction is
    /// listed once on each side.
    #[test]
    fn sums_match_the_sequential_gather_bit_for_bit() {
        for &(n, m) in &[(150usize, 700usize), (9, 20), (64, 0), (200, 2000)] {
            let (csr, rows) = case(n, m);
            let e: usize = (0..n).map(|i| csr.count(i)).sum();
            assert_eq!(e, 2 * rows.len(), "every entry once per side");
            let mut empty = 0;
            for i in 0..n {
                let (mut f, mut t) = ([0.0; 4], [0.0; 4]);
                csr.add::<true>(i, &rows, &mut f, &mut t);
                let (mut g, mut u) = ([0.0; 4], [0.0; 4]);
                csr.add::<false>(i, &rows, &mut g, &mut u);
                let (mut pf, mut pt) = ([0.0; 4], [0.0; 4]);
                let a = &rows[csr.a_start[i] as usize..csr.a_start[i + 1] as usize];
                let b = &csr.b_inc[csr.b_start[i] as usize..csr.b_start[i + 1] as usize];
                portable::<true>(a, b, &rows, &mut pf, &mut pt);
                assert_eq!(pf.map(f64::to_bits), f.map(f64::to_bits));
                assert_eq!(pt.map(f64::to_bits), t.map(f64::to_bits));
                let r = reference(i, &csr, &rows);
                for c in 0..3 {
                    assert_eq!(f[c].to_bits(), r[c].to_bits(), "particle {i} force {c}");
                    assert_eq!(
                        t[c].to_bits(),
                        r[3 + c].to_bits(),
                        "particle {i} torque {c}"
                    );
                    assert_eq!(g[c].to_bits(), r[c].to_bits());
                    assert_eq!(u[c].to_bits(), 0);
                }
                empty += usize::from(csr.count(i) == 0);
            }
            if m == 0 {
                assert_eq!(empty, n);
            }
        }
    }
}
