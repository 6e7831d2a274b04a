//! Per-particle sums of the interaction results (pass 2 of the force stage).
//!
//! No physics of its own: particle `i` receives `F_i = Σ_{k: a_k = i} f_k − Σ_{k: b_k = i} f_k`
//! and `T_i = Σ_{a_k = i} l_{a,k}·t_k + Σ_{b_k = i} l_{b,k}·t_k` from the per-interaction
//! results of [`crate::bonds`] (Newton's third law for the forces; `t_k = n_k × F_{s,k}`,
//! each side with its own lever arm). The lists are in CSR form ([`Csr`]), one merged list
//! per particle, its interactions as `a` then as `b`, each entry an interaction index with
//! its side in the top bit, so that a particle's sum is one loop without branches on the side
//! (one mispredicted loop exit per particle instead of two separate `a` and `b` loops; the
//! measured gain is in docs/validation.md).
//!
//! A result row ([`crate::bonds::Row`], one cache line) holds `f` and `l_a` in its first four
//! values and `t` and `l_b` in the last four, so one entry is added with two 4-wide vector
//! loads, a sign flip of `f` for the `b` side, a broadcast of the side's lever arm, a
//! multiply and two adds; the fourth lanes of the sums collect lever arms and are discarded.
//!
//! Each particle's entries have a fixed order (its interactions as `a`, ascending, then as
//! `b`, ascending), so the sum, and therefore the run, does not depend on the thread count.
//! The result is the plain sequential sum in that order, bit for bit (the torque terms
//! `l·t` are rounded products, as if stored, then added).

use crate::bonds::{Row, LA};
use saxum_core::simd::Path;

/// Top bit of a list entry: the particle is the interaction's `b`.
const B_SIDE: u32 = 1 << 31;

/// The per-particle lists of an interaction set in CSR form: particle `i`'s entries are
/// `ent[start[i]..start[i + 1]]`, its interactions as `a`, then as `b` (ascending interaction
/// index each; `b` entries carry the top bit).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Csr {
    start: Vec<u32>,
    ent: Vec<u32>,
}

impl Csr {
    /// The lists of the interactions `pairs` (`(a, b)`, sorted by `a`) between `n` particles.
    ///
    /// # Panics
    /// When a sphere index is not below `n`, the pairs are not sorted by `a`, or there are
    /// 2³¹ interactions or more.
    pub fn of(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut a_count = vec![0u32; n];
        let mut b_start = vec![0u32; n + 1];
        let mut last = 0;
        let mut m = 0usize;
        for (a, b) in pairs.clone() {
            assert!(a >= last, "interactions not sorted by a");
            last = a;
            a_count[a as usize] += 1;
            b_start[b as usize + 1] += 1;
            m += 1;
        }
        assert!(
            m < B_SIDE as usize,
            "too many interactions for 31-bit indices"
        );
        for i in 0..n {
            b_start[i + 1] += b_start[i];
        }
        let mut fill = b_start.clone();
        let mut b_inc = vec![0u32; m];
        for (k, (_, b)) in pairs.enumerate() {
            b_inc[fill[b as usize] as usize] = k as u32;
            fill[b as usize] += 1;
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut ent = Vec::with_capacity(2 * m);
        start.push(0);
        let mut a0 = 0u32;
        for i in 0..n {
            ent.extend(a0..a0 + a_count[i]);
            a0 += a_count[i];
            let b = &b_inc[b_start[i] as usize..b_start[i + 1] as usize];
            ent.extend(b.iter().map(|&k| k | B_SIDE));
            start.push(ent.len() as u32);
        }
        Csr { start, ent }
    }

    /// Particles.
    pub fn particles(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Entries of particle `i` (as `a` and as `b`).
    pub fn count(&self, i: usize) -> usize {
        (self.start[i + 1] - self.start[i]) as usize
    }

    /// Particle `i`'s entries: `(interaction, is b)`, in summation order.
    pub fn entries(&self, i: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.ent[self.start[i] as usize..self.start[i + 1] as usize]
            .iter()
            .map(|&e| ((e & !B_SIDE) as usize, e & B_SIDE != 0))
    }

    /// Adds the results `rows` of particle `i`'s interactions, as `a` (force `+f`, torque
    /// `l_a·t`) then as `b` (`−f`, `l_b·t`), each in ascending order, to the sums `f` and `t`
    /// (components in lanes 0–2; lane 3 is scratch). Torques only when `ROT`. With AVX2
    /// (paths [`Avx2`](saxum_core::simd::Avx2) and [`Avx512`](saxum_core::simd::Avx512))
    /// the sums are 4-wide vector code, otherwise plain code; the same sums bit for bit.
    ///
    /// # Panics
    /// When `i` is not a particle of the lists or `rows` is shorter than the interactions.
    #[inline(always)]
    pub fn add<const ROT: bool, P: Path>(
        &self,
        p: P,
        i: usize,
        rows: &[Row],
        f: &mut [f64; 4],
        t: &mut [f64; 4],
    ) {
        let e = &self.ent[self.start[i] as usize..self.start[i + 1] as usize];
        #[cfg(target_arch = "x86_64")]
        if let Some(a) = p.avx2() {
            return avx2::<ROT>(a, e, rows, f, t);
        }
        let _ = p;
        portable::<ROT>(e, rows, f, t);
    }
}

/// Sign masks of the two sides (+0 leaves a value as it is, −0 flips its sign).
#[cfg(target_arch = "x86_64")]
static SIGN: [[f64; 4]; 2] = [[0.0; 4], [-0.0; 4]];

/// With AVX2 (also on AVX-512 machines): 4-wide sums, each half row one 256-bit load; the
/// side selects the sign mask and the lever arm, without a branch.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[inline(always)]
fn avx2<const ROT: bool>(
    _token: saxum_core::simd::Avx2,
    ents: &[u32],
    rows: &[Row],
    f: &mut [f64; 4],
    t: &mut [f64; 4],
) {
    use std::arch::x86_64::*;
    // SAFETY: the token proves AVX2; every pointer comes from a reference to a row (8
    // contiguous f64, loads at offsets 0 and 4, the lever arm at 3 or 7) or to `f`, `t` (4
    // f64); unaligned accesses.
    unsafe {
        let mut sf = _mm256_loadu_pd(f.as_ptr());
        let mut st = _mm256_loadu_pd(t.as_ptr());
        for &e in ents {
            let side = (e >> 31) as usize;
            let r = &rows[(e & !B_SIDE) as usize];
            let p = r.0.as_ptr();
            // Exact negation of `f` on the `b` side (sign flip), then the add: `s + (−f)`.
            let sign = _mm256_loadu_pd(SIGN[side].as_ptr());
            sf = _mm256_add_pd(sf, _mm256_xor_pd(_mm256_loadu_pd(p), sign));
            if ROT {
                let l = _mm256_broadcast_sd(&r.0[LA + 4 * side]);
                st = _mm256_add_pd(st, _mm256_mul_pd(_mm256_loadu_pd(p.add(4)), l));
            }
        }
        _mm256_storeu_pd(f.as_mut_ptr(), sf);
        _mm256_storeu_pd(t.as_mut_ptr(), st);
    }
}

/// The same sums in plain code: the path without AVX2, and a reference in the tests.
#[inline(always)]
fn portable<const ROT: bool>(ents: &[u32], rows: &[Row], f: &mut [f64; 4], t: &mut [f64; 4]) {
    for &e in ents {
        let side = (e >> 31) as usize;
        let r = &rows[(e & !B_SIDE) as usize].0;
        for c in 0..4 {
            f[c] += if side == 1 { -r[c] } else { r[c] };
        }
        if ROT {
            for c in 0..4 {
                t[c] += r[4 + c] * r[LA + 4 * side];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bonds::LB;
    use saxum_core::rng::unit;
    use saxum_core::simd::{Level, Selected};

    /// Random interactions between `n` particles (sorted by `a`, as the solver stores them),
    /// their lists and random results.
    fn case(n: usize, m: usize) -> (Vec<(u32, u32)>, Csr, Vec<Row>) {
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
        (pairs, csr, rows)
    }

    /// The sums component by component, as separate arrays of forces and torques would give
    /// them: per particle, its interactions as `a`, then as `b`, each ascending.
    fn reference(i: usize, pairs: &[(u32, u32)], o: &[Row]) -> [f64; 6] {
        let mut s = [0.0; 6];
        for (k, _) in pairs.iter().enumerate().filter(|p| p.1 .0 as usize == i) {
            let r = &o[k].0;
            for c in 0..3 {
                s[c] += r[c];
                s[3 + c] += r[4 + c] * r[LA];
            }
        }
        for (k, _) in pairs.iter().enumerate().filter(|p| p.1 .1 as usize == i) {
            let r = &o[k].0;
            for c in 0..3 {
                s[c] -= r[c];
                s[3 + c] += r[4 + c] * r[LB];
            }
        }
        s
    }

    type Sums = ([f64; 4], [f64; 4]);

    /// Particle `i`'s sums on path `p`, with and without torques.
    fn sums<P: Path>(p: P, csr: &Csr, i: usize, rows: &[Row]) -> (Sums, Sums) {
        p.vectorize(|| {
            let (mut f, mut t) = ([0.0; 4], [0.0; 4]);
            csr.add::<true, P>(p, i, rows, &mut f, &mut t);
            let (mut g, mut u) = ([0.0; 4], [0.0; 4]);
            csr.add::<false, P>(p, i, rows, &mut g, &mut u);
            ((f, t), (g, u))
        })
    }

    /// On every SIMD path this CPU supports, the vector and the plain sums equal the component-wise sequential sums bit for bit,
    /// with and without torques, for uneven lists and particles without interactions; every
    /// interaction is listed once on each side.
    #[test]
    fn sums_match_the_sequential_gather_bit_for_bit() {
        for &(n, m) in &[(150usize, 700usize), (9, 20), (64, 0), (200, 2000)] {
            let (pairs, csr, rows) = case(n, m);
            assert_eq!(csr.particles(), n);
            let e: usize = (0..n).map(|i| csr.count(i)).sum();
            assert_eq!(e, 2 * rows.len(), "every entry once per side");
            for i in 0..n {
                for level in Level::all_supported() {
                    let ((f, t), (g, u)) = match Selected::of(level).expect("supported") {
                        Selected::Baseline(p) => sums(p, &csr, i, &rows),
                        Selected::Avx2(p) => sums(p, &csr, i, &rows),
                        Selected::Avx512(p) => sums(p, &csr, i, &rows),
                    };
                    let (mut pf, mut pt) = ([0.0; 4], [0.0; 4]);
                    let e = &csr.ent[csr.start[i] as usize..csr.start[i + 1] as usize];
                    portable::<true>(e, &rows, &mut pf, &mut pt);
                    assert_eq!(pf.map(f64::to_bits), f.map(f64::to_bits));
                    assert_eq!(pt.map(f64::to_bits), t.map(f64::to_bits));
                    let r = reference(i, &pairs, &rows);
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
                    // The entries: `a` side first, then `b`, each ascending.
                    let en: Vec<(usize, bool)> = csr.entries(i).collect();
                    assert!(en.windows(2).all(|w| (w[0].1, w[0].0) < (w[1].1, w[1].0)));
                    for &(k, b) in &en {
                        let (pa, pb) = pairs[k];
                        assert_eq!(if b { pb } else { pa } as usize, i);
                    }
                }
            }
        }
    }
}
