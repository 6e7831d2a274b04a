//! Per-particle sums of the interaction results (pass 2 of the force stage), lane-parallel.
//!
//! No physics of its own: particle `i` receives `F_i = Σ_{k: a_k = i} f_k − Σ_{k: b_k = i} f_k`
//! and `T_i = Σ_{a_k = i} τ^a_k + Σ_{b_k = i} τ^b_k` from the per-interaction results of
//! [`crate::bonds`] (Newton's third law for the forces; the torques carry their own lever
//! arms). The sum is a sparse incidence-matrix product, stored here in the SELL-C format of
//! Kreutzer et al. (2014, SIAM J. Sci. Comput. 36, C401): particles in chunks of [`W`]
//! consecutive slots, the entries of each chunk column-major and padded to the chunk's
//! longest list, so that one column adds one entry to each of the `W` particles at once
//! (one hardware gather per component with AVX-512; scalar loads into 256-bit vectors with
//! AVX2, whose hardware gathers are slower on Zen 3; a scalar loop elsewhere).
//!
//! Within windows of [`WINDOW`] consecutive particles, the particles are ordered by their
//! number of entries before they are cut into chunks (the σ of SELL-C-σ), so that a chunk's
//! lists have similar lengths and little padding (in the 10k-sphere bench specimen 92% of the
//! slots are entries, against 64% with chunks of consecutive particles).
//!
//! Each particle's entries keep a fixed order (its interactions as `a`, ascending, then as
//! `b`, ascending), so the sum, and therefore the run, does not depend on the thread count.
//! Padding entries point to the padding lane after the last interaction (always present,
//! with zero results, see [`crate::bonds::Bonds`]); they are masked out (AVX-512, plain code)
//! or add ±0 to a sum that started at +0 (AVX2), which changes no bit. The result is the plain
//! sequential sum in that order, bit for bit.

use crate::bonds::{BlockOut, W};

/// `f64`s per [`BlockOut`]: force, torque on `a`, torque on `b`, three rows of `W` each.
const OUT_LEN: usize = 9 * W;
const _: () = assert!(std::mem::size_of::<BlockOut>() == OUT_LEN * 8);
/// Offset of the torque-on-`a` rows in a [`BlockOut`] (the `b` rows follow after `3·W`).
const TA: u32 = 3 * W as u32;

/// Particles per sorting window (a multiple of [`W`]).
pub const WINDOW: usize = 64;
const _: () = assert!(WINDOW.is_multiple_of(W) && WINDOW <= 256);

/// The order of the particles in the chunks: within each window of [`WINDOW`] particles,
/// by decreasing `count` (stable, so ties keep their order). Returns, per slot, the
/// particle's index within its window.
pub fn window_order(count: &[usize]) -> Vec<u8> {
    let mut order = Vec::with_capacity(count.len());
    for (w, cs) in count.chunks(WINDOW).enumerate() {
        let mut loc: Vec<u8> = (0..cs.len() as u8).collect();
        loc.sort_by_key(|&l| std::cmp::Reverse(cs[l as usize]));
        debug_assert!(w * WINDOW + loc.len() <= count.len());
        order.extend(loc);
    }
    order
}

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

/// The incidence of one interaction set (bonds or contacts) in SELL-[`W`]-[`WINDOW`] form.
#[derive(Debug, Clone, Default)]
pub struct Incidence {
    /// Per slot: the particle's index within its window ([`window_order`]).
    order: Vec<u8>,
    /// Columns of chunk `c`: `start[c]..start[c + 1]`.
    start: Vec<u32>,
    /// Per column and lane: offset (in `f64`) of the entry's force `x` component in the flat
    /// result table (`y`, `z` follow at `+W`, `+2W`; its torques at `+TA`, `+2·TA`).
    off: Vec<[u32; W]>,
    /// Per column: lanes whose entry is the `b` side (force negated, torque on `b`).
    side_b: Vec<u8>,
    /// Per column: lanes with an entry (the others are padding).
    valid: Vec<u8>,
    /// Length (in `f64`) of the result table that every offset stays inside.
    need: usize,
}

impl Incidence {
    /// Rebuilds the table from the lists `csr` of the interactions; the particles fill the
    /// chunks in the window order `order` (from [`window_order`]). Reuses the buffers
    /// (allocates only when they grow).
    ///
    /// # Panics
    /// When the lists or the order do not describe the same particles, an interaction index is
    /// out of range, or the table is too large for 32-bit offsets.
    pub fn rebuild(&mut self, csr: &Csr, order: &[u8]) {
        let n = csr.particles();
        let (a_start, b_start, b_inc) = (&csr.a_start, &csr.b_start, &csr.b_inc);
        assert!(b_start.len() == n + 1 && order.len() == n);
        for (w, o) in order.chunks(WINDOW).enumerate() {
            let mut seen = [false; WINDOW];
            for &l in o {
                assert!(
                    w * WINDOW + (l as usize) < n && !seen[l as usize],
                    "not a window order"
                );
                seen[l as usize] = true;
            }
        }
        self.order.clear();
        self.order.extend_from_slice(order);
        // Every interaction has an `a` side, so `a_start[n]` counts them.
        let count = a_start[n] as usize;
        assert!(b_inc.len() == count && b_inc.iter().all(|&k| (k as usize) < count));
        // The results hold a padding lane (zero results) after the last interaction, lane
        // `count` (see [`crate::bonds::Bonds`]): padding entries point there.
        let need = (count + 1).div_ceil(W) * OUT_LEN;
        // The gathers take signed 32-bit element offsets.
        assert!(
            need <= i32::MAX as usize,
            "too many interactions for 32-bit offsets"
        );
        let chunks = n.div_ceil(W);
        self.need = need;
        self.start.clear();
        self.off.clear();
        self.side_b.clear();
        self.valid.clear();
        self.start.push(0);
        let offset = |k: u32| (k / W as u32) * OUT_LEN as u32 + k % W as u32;
        for c in 0..chunks {
            let lanes = (n - c * W).min(W);
            let len = |i: usize| csr.count(i);
            let part = |l: usize| (c * W / WINDOW) * WINDOW + order[c * W + l] as usize;
            let cols = (0..lanes).map(|l| len(part(l))).max().unwrap_or(0);
            for j in 0..cols {
                let (mut off, mut sb, mut va) = ([offset(count as u32); W], 0u8, 0u8);
                for l in 0..lanes {
                    let i = part(l);
                    let na = (a_start[i + 1] - a_start[i]) as usize;
                    if j < na {
                        off[l] = offset(a_start[i] + j as u32);
                        va |= 1 << l;
                    } else if j < len(i) {
                        off[l] = offset(b_inc[b_start[i] as usize + j - na]);
                        va |= 1 << l;
                        sb |= 1 << l;
                    }
                }
                self.off.push(off);
                self.side_b.push(sb);
                self.valid.push(va);
            }
            self.start.push(self.off.len() as u32);
        }
    }

    /// Per slot, the particle's index within its window (slot `c·W + l` is lane `l` of chunk
    /// `c`).
    pub fn order(&self) -> &[u8] {
        &self.order
    }

    /// Adds the entries of chunk `c` (slots `c·W ..`) to the lane sums `s` (force `x, y, z`,
    /// then torque `x, y, z` when `ROT`), reading the results `outs`.
    ///
    /// # Panics
    /// When `outs` is shorter than the interaction set the table was built for, or `c` is not
    /// a chunk of it.
    #[inline(always)]
    pub fn add<const ROT: bool>(&self, c: usize, outs: &[BlockOut], s: &mut [[f64; W]; 6]) {
        assert!(outs.len() * OUT_LEN >= self.need && c + 1 < self.start.len());
        let cols = self.start[c] as usize..self.start[c + 1] as usize;
        imp::<ROT>(
            outs,
            &self.off[cols.clone()],
            &self.side_b[cols.clone()],
            &self.valid[cols],
            s,
        );
    }
}

#[cfg(saxum_avx512)]
#[allow(unsafe_code)]
#[inline(always)]
fn imp<const ROT: bool>(
    outs: &[BlockOut],
    off: &[[u32; W]],
    side_b: &[u8],
    valid: &[u8],
    s: &mut [[f64; W]; 6],
) {
    use std::arch::x86_64::*;
    // SAFETY: `BlockOut` is `repr(C)` with only `f64` rows (size checked above), so `outs` is
    // `outs.len()·OUT_LEN` contiguous `f64`. [`Incidence::rebuild`] stores offsets
    // `(k/W)·OUT_LEN + k%W` of interactions `k` below `need/OUT_LEN·W`; the largest element
    // read is that plus `2·TA + 2·W < OUT_LEN`, inside `need`, and [`Incidence::add`] checked
    // `need ≤ outs.len()·OUT_LEN`. Padding lanes (offset of the padding lane) are masked out
    // of the gathers. `off[j]` and each `s[c]` are `W` = 8 contiguous values (unaligned
    // accesses).
    unsafe {
        let base = outs.as_ptr() as *const f64;
        let sign = _mm512_set1_epi64(i64::MIN);
        let mut acc = [_mm512_setzero_pd(); 6];
        for (c, a) in acc.iter_mut().enumerate() {
            *a = _mm512_loadu_pd(s[c].as_ptr());
        }
        let ta = _mm256_set1_epi32(TA as i32);
        for j in 0..off.len() {
            let kv: __mmask8 = valid[j];
            let kb: __mmask8 = side_b[j];
            let o = _mm256_loadu_si256(off[j].as_ptr() as *const __m256i);
            for c in 0..3 {
                let g = _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), kv, o, base.add(c * W));
                // Exact negation of the `b` lanes (sign flip), then a masked add: the same
                // operations as `s -= f` / `s += f`, padding lanes untouched.
                let g = _mm512_castsi512_pd(_mm512_mask_xor_epi64(
                    _mm512_castpd_si512(g),
                    kb,
                    _mm512_castpd_si512(g),
                    sign,
                ));
                acc[c] = _mm512_mask_add_pd(acc[c], kv, acc[c], g);
            }
            if ROT {
                // Torque rows: `TA` ahead for `a` lanes, `2·TA` for `b` lanes.
                let ot =
                    _mm256_mask_add_epi32(_mm256_add_epi32(o, ta), kb, _mm256_add_epi32(o, ta), ta);
                for c in 0..3 {
                    let g =
                        _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), kv, ot, base.add(c * W));
                    acc[3 + c] = _mm512_mask_add_pd(acc[3 + c], kv, acc[3 + c], g);
                }
            }
        }
        for (c, a) in acc.iter().enumerate() {
            _mm512_storeu_pd(s[c].as_mut_ptr(), *a);
        }
    }
}

/// The same sums with AVX2. Zen 3's hardware gathers are slower than scalar loads here
/// (gather stage 0.55 against 0.36 ms per step at 10k spheres), so each row of a column is
/// assembled from four scalar loads per half. Padding entries point to the padding lane
/// after the last interaction, whose results are zero, so they are added without a mask:
/// a sum that starts at +0 is never −0, and adding ±0 to it changes no bit.
#[cfg(saxum_avx2)]
#[allow(unsafe_code)]
#[inline(always)]
fn imp<const ROT: bool>(
    outs: &[BlockOut],
    off: &[[u32; W]],
    side_b: &[u8],
    _valid: &[u8],
    s: &mut [[f64; W]; 6],
) {
    use std::arch::x86_64::*;
    // SAFETY: every offset, padding included, is that of an interaction `k ≤ count` (the
    // padding lane), `(k/W)·OUT_LEN + k%W`; the largest element read is that plus
    // `2·TA + 2·W < OUT_LEN`, inside `need`, which [`Incidence::add`] checked against
    // `outs`. `off[j]` and each half of `s[c]` are contiguous values (unaligned accesses).
    unsafe {
        let base = outs.as_ptr() as *const f64;
        let sign = _mm256_set1_pd(-0.0);
        let mut acc = [[_mm256_setzero_pd(); 2]; 6];
        for (c, a) in acc.iter_mut().enumerate() {
            a[0] = _mm256_loadu_pd(s[c].as_ptr());
            a[1] = _mm256_loadu_pd(s[c].as_ptr().add(4));
        }
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        // Row `row` of the entries `o` of half `h`.
        let load = |o: &[u32; W], h: usize, row: usize| {
            let p = |l: usize| *base.add(o[4 * h + l] as usize + row);
            _mm256_setr_pd(p(0), p(1), p(2), p(3))
        };
        let ta = _mm256_set1_epi32(TA as i32);
        for j in 0..off.len() {
            // Lane mask (all ones per 32-bit lane) of the `b` entries, and its 64-bit halves
            // reduced to the sign bit.
            let kb32 = _mm256_cmpeq_epi32(
                _mm256_and_si256(_mm256_set1_epi32(side_b[j] as i32), bits),
                bits,
            );
            let kb = [
                _mm256_and_pd(
                    _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_castsi256_si128(kb32))),
                    sign,
                ),
                _mm256_and_pd(
                    _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_extracti128_si256::<1>(kb32))),
                    sign,
                ),
            ];
            for c in 0..3 {
                for h in 0..2 {
                    // Exact negation of the `b` lanes (sign flip).
                    let g = _mm256_xor_pd(load(&off[j], h, c * W), kb[h]);
                    acc[c][h] = _mm256_add_pd(acc[c][h], g);
                }
            }
            if ROT {
                // Torque rows: `TA` ahead for `a` lanes, `2·TA` for `b` lanes.
                let o = _mm256_loadu_si256(off[j].as_ptr() as *const __m256i);
                let ot = _mm256_add_epi32(_mm256_add_epi32(o, ta), _mm256_and_si256(kb32, ta));
                let mut ot_u = [0u32; W];
                _mm256_storeu_si256(ot_u.as_mut_ptr() as *mut __m256i, ot);
                for c in 0..3 {
                    for h in 0..2 {
                        acc[3 + c][h] = _mm256_add_pd(acc[3 + c][h], load(&ot_u, h, c * W));
                    }
                }
            }
        }
        for (c, a) in acc.iter().enumerate() {
            _mm256_storeu_pd(s[c].as_mut_ptr(), a[0]);
            _mm256_storeu_pd(s[c].as_mut_ptr().add(4), a[1]);
        }
    }
}

#[cfg(not(any(saxum_avx512, saxum_avx2)))]
use portable as imp;

/// The same sums in plain code: the path without AVX-512, and the reference of the vector
/// path in the tests.
#[cfg_attr(any(saxum_avx512, saxum_avx2), allow(dead_code))]
#[inline(always)]
fn portable<const ROT: bool>(
    outs: &[BlockOut],
    off: &[[u32; W]],
    side_b: &[u8],
    valid: &[u8],
    s: &mut [[f64; W]; 6],
) {
    let val = |o: u32, row: u32| -> f64 {
        let o = o + row;
        let blk = &outs[o as usize / OUT_LEN];
        let r = o as usize % OUT_LEN;
        let (q, l) = (r / W, r % W);
        match q {
            0..=2 => blk.f[q][l],
            3..=5 => blk.ta[q - 3][l],
            _ => blk.tb[q - 6][l],
        }
    };
    for j in 0..off.len() {
        for l in 0..W {
            if valid[j] & (1 << l) == 0 {
                continue;
            }
            let b = side_b[j] & (1 << l) != 0;
            let o = off[j][l];
            for c in 0..3 {
                let f = val(o, (c * W) as u32);
                s[c][l] += if b { -f } else { f };
            }
            if ROT {
                let t0 = if b { 2 * TA } else { TA };
                for c in 0..3 {
                    s[3 + c][l] += val(o, t0 + (c * W) as u32);
                }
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
    #[allow(clippy::type_complexity)]
    fn case(n: usize, m: usize) -> (Csr, Vec<BlockOut>) {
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
        let mut outs = vec![
            BlockOut {
                f: [[0.0; W]; 3],
                ta: [[0.0; W]; 3],
                tb: [[0.0; W]; 3],
            };
            (pairs.len() + 1).div_ceil(W)
        ];
        for k in 0..pairs.len() {
            let (o, l) = (&mut outs[k / W], k % W);
            let r = |q: u64| unit(4, k as u64, q, 0) - 0.5;
            for c in 0..3 {
                o.f[c][l] = r(c as u64);
                o.ta[c][l] = r(3 + c as u64);
                o.tb[c][l] = r(6 + c as u64);
            }
        }
        (csr, outs)
    }

    /// The gather it replaces: per particle, its interactions as `a`, then as `b`.
    fn reference(i: usize, csr: &Csr, o: &[BlockOut]) -> [f64; 6] {
        let (a_start, b_start, b_inc) = (&csr.a_start, &csr.b_start, &csr.b_inc);
        let mut s = [0.0; 6];
        for k in a_start[i] as usize..a_start[i + 1] as usize {
            let (b, l) = (&o[k / W], k % W);
            for c in 0..3 {
                s[c] += b.f[c][l];
                s[3 + c] += b.ta[c][l];
            }
        }
        for &k in &b_inc[b_start[i] as usize..b_start[i + 1] as usize] {
            let (b, l) = (&o[k as usize / W], k as usize % W);
            for c in 0..3 {
                s[c] -= b.f[c][l];
                s[3 + c] += b.tb[c][l];
            }
        }
        s
    }

    /// Lane-parallel sums equal the per-particle sequential sums bit for bit, in the vector
    /// and the plain path, with and without torques, for windows with uneven lists, empty
    /// particles and a last window and chunk that are not full.
    #[test]
    fn sums_match_the_sequential_gather_bit_for_bit() {
        for &(n, m) in &[(150usize, 700usize), (9, 20), (64, 0), (200, 2000)] {
            let (csr, outs) = case(n, m);
            let count: Vec<usize> = (0..n).map(|i| csr.count(i)).collect();
            let order = window_order(&count);
            let mut inc = Incidence::default();
            inc.rebuild(&csr, &order);
            let e: u32 = inc.valid.iter().map(|v| v.count_ones()).sum();
            assert_eq!(e as usize, 2 * csr.a_start[n] as usize, "every entry once");
            for c in 0..n.div_ceil(W) {
                let cols = inc.start[c] as usize..inc.start[c + 1] as usize;
                let mut s = [[0.0; W]; 6];
                inc.add::<true>(c, &outs, &mut s);
                let mut p = [[0.0; W]; 6];
                portable::<true>(
                    &outs,
                    &inc.off[cols.clone()],
                    &inc.side_b[cols.clone()],
                    &inc.valid[cols.clone()],
                    &mut p,
                );
                let mut f = [[0.0; W]; 6];
                inc.add::<false>(c, &outs, &mut f);
                for l in 0..W.min(n - c * W) {
                    let i = (c * W / WINDOW) * WINDOW + order[c * W + l] as usize;
                    let r = reference(i, &csr, &outs);
                    for q in 0..6 {
                        assert_eq!(s[q][l].to_bits(), r[q].to_bits(), "particle {i} row {q}");
                        assert_eq!(p[q][l].to_bits(), r[q].to_bits());
                        let want = if q < 3 { r[q] } else { 0.0 };
                        assert_eq!(f[q][l].to_bits(), want.to_bits());
                    }
                }
            }
        }
    }

    /// Sorting by list length within windows cuts the padding; every particle keeps its window.
    #[test]
    fn window_order_sorts_within_windows() {
        let count: Vec<usize> = (0..150).map(|i| (i * 7919) % 13).collect();
        let order = window_order(&count);
        assert_eq!(order.len(), 150);
        for (w, o) in order.chunks(WINDOW).enumerate() {
            let c: Vec<usize> = o.iter().map(|&l| count[w * WINDOW + l as usize]).collect();
            assert!(c.windows(2).all(|p| p[0] >= p[1]));
            let mut s: Vec<u8> = o.to_vec();
            s.sort();
            assert_eq!(s, (0..o.len() as u8).collect::<Vec<_>>());
        }
    }
}
