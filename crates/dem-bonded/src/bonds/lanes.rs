//! Lane gathers and stores: field `c` of record `idx[o + i]` of a table into lane `i` of a
//! group of `G` lanes starting at lane `o` of a block, and a group's results back into
//! rows, for each SIMD path of [`saxum_core::simd`] (the path is a type parameter, chosen at
//! run time by [`Bonds::eval`](super::Bonds::eval)). With AVX-512 a group is 8 lanes: the
//! particle records are loaded whole (one 512-bit load per lane, then an 8×8 transpose) and
//! the velocities with one hardware gather per component (on Intel both are faster than
//! assembling each value from a scalar load and an insert; measured: docs/validation.md).
//! With AVX2 a group is 4 lanes ([`pairs`]): two 256-bit loads per record and one masked
//! load per velocity row, the differences taken on whole rows, then 4×4 transposes (Zen 3's
//! hardware gathers are slower than plain loads). The baseline path (4 lanes) is plain code.
//!
//! The `unsafe` of the bonded kernel is here, allowed for this module only: the vector code
//! takes the token of its path ([`Avx2`], [`Avx512`]), which exists only on a CPU with those
//! features; the indices are clamped into the table inside, so the functions are safe for
//! any input, and every path gives the results of the plain code ([`portable`],
//! [`composed_pairs`], [`portable_store_rows`]; unit test).
#![allow(unsafe_code)]

use super::{Row, W};
#[cfg(target_arch = "x86_64")]
use saxum_core::simd::{Avx2, Avx512};
use saxum_core::simd::{Level, Path};

/// Lanes per group of a path: one vector register of f64.
pub const fn group(level: Level) -> usize {
    match level {
        Level::Avx512 => 8,
        Level::Avx2 | Level::Baseline => 4,
    }
}

const _: () = assert!(W.is_multiple_of(group(Level::Avx512)));
const _: () = assert!(W.is_multiple_of(group(Level::Avx2)));

/// The rows `table[min(idx[o + i], len − 1)]` of the group's lanes. Panics on an empty
/// table or when `o + G > W`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn rows<'a, const F: usize, const G: usize>(
    table: &'a [[f64; F]],
    idx: &[u32; W],
    o: usize,
) -> [&'a [f64; F]; G] {
    assert!(!table.is_empty());
    let n1 = table.len() - 1;
    let idx = &idx[o..o + G];
    std::array::from_fn(|i| &table[(idx[i] as usize).min(n1)])
}

/// `out[c][i] = table[min(idx[o + i], len − 1)][c]` for `c < K` (K ≤ F). Panics on an
/// empty table, one too long for 32-bit element offsets, or `o + G > W`.
#[inline(always)]
pub fn gather<P: Path, const F: usize, const K: usize, const G: usize>(
    _p: P,
    table: &[[f64; F]],
    idx: &[u32; W],
    o: usize,
) -> [[f64; G]; K] {
    const { assert!(G == group(P::LEVEL)) };
    assert!(!table.is_empty() && K <= F && table.len() * F <= i32::MAX as usize);
    assert!(o + G <= W);
    #[cfg(target_arch = "x86_64")]
    if let Some(t) = _p.avx512() {
        return x86::gather8(t, table, idx, o);
    }
    portable(table, idx, o)
}

/// What the kernel needs of the two spheres of a group's lanes, field-major.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pairs<const G: usize> {
    /// Centre vector `x_b − x_a`.
    pub d: [[f64; G]; 3],
    /// Radii.
    pub ra: [f64; G],
    pub rb: [f64; G],
    /// Angular velocities.
    pub wa: [[f64; G]; 3],
    pub wb: [[f64; G]; 3],
    /// Relative velocity `v_b − v_a`.
    pub u: [[f64; G]; 3],
}

/// [`Pairs`] of the lanes `o..o + G` of the bonds `(a[l], b[l])` from the records and
/// the velocities (indices clamped as in [`gather`]), composed of the field gathers and
/// lane-wise differences: the baseline and AVX-512 paths, and the reference of the AVX2
/// path in the tests.
#[inline(always)]
pub(super) fn composed_pairs<P: Path, const G: usize>(
    p: P,
    rec: &[[f64; 8]],
    vel: &[[f64; 3]],
    a: &[u32; W],
    b: &[u32; W],
    o: usize,
) -> Pairs<G> {
    let (ga, gb) = (records(p, rec, a, o), records(p, rec, b, o));
    let (va, vb) = (
        gather::<P, 3, 3, G>(p, vel, a, o),
        gather::<P, 3, 3, G>(p, vel, b, o),
    );
    let diff = |x: &[[f64; G]], y: &[[f64; G]]| -> [[f64; G]; 3] {
        std::array::from_fn(|c| std::array::from_fn(|i| y[c][i] - x[c][i]))
    };
    Pairs {
        d: diff(&ga[..3], &gb[..3]),
        ra: ga[super::RAD],
        rb: gb[super::RAD],
        wa: [ga[4], ga[5], ga[6]],
        wb: [gb[4], gb[5], gb[6]],
        u: diff(&va, &vb),
    }
}

/// [`Pairs`] of the lanes `o..o + G`: with AVX2 (and not AVX-512) the differences are
/// taken on whole rows before the transposes (the first record halves give `x_b − x_a` and
/// 0, the velocity rows `v_b − v_a`), so a group needs four 4×4 transposes instead of six;
/// the same subtractions, so the same values bit for bit. Otherwise [`composed_pairs`].
#[inline(always)]
pub fn pairs<P: Path, const G: usize>(
    p: P,
    rec: &[[f64; 8]],
    vel: &[[f64; 3]],
    a: &[u32; W],
    b: &[u32; W],
    o: usize,
) -> Pairs<G> {
    #[cfg(target_arch = "x86_64")]
    if let (Level::Avx2, Some(t)) = (P::LEVEL, p.avx2()) {
        return x86::pairs4(t, rec, vel, a, b, o);
    }
    composed_pairs(p, rec, vel, a, b, o)
}

/// The whole records `rec[min(idx[o + i], len − 1)]`, field-major: with AVX-512 one
/// 512-bit load per lane and an 8×8 transpose instead of a gather per field; otherwise
/// plain code.
#[inline(always)]
pub fn records<P: Path, const G: usize>(
    p: P,
    rec: &[[f64; 8]],
    idx: &[u32; W],
    o: usize,
) -> [[f64; G]; 8] {
    #[cfg(target_arch = "x86_64")]
    if let Some(t) = p.avx512() {
        return x86::records8(t, rec, idx, o);
    }
    gather::<P, 8, 8, G>(p, rec, idx, o)
}

/// Stores a group's field-major results `res` as the rows `out[o..o + G]`
/// (`res[c][i]` → `out[o + i][c]`): one 8×8 transpose with AVX-512, one 4×4 transpose per
/// half row with AVX2, plain code otherwise.
#[inline(always)]
pub fn store_rows<P: Path, const G: usize>(
    p: P,
    res: &[[f64; G]; 8],
    out: &mut [Row; W],
    o: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(t) = p.avx512() {
            return x86::store_rows8(t, res, out, o);
        }
        if let Some(t) = p.avx2() {
            return x86::store_rows4(t, res, out, o);
        }
    }
    let _ = p;
    portable_store_rows(res, out, o)
}

/// Stores the group's results as rows (plain code): the baseline path, and the reference
/// of the vector paths in the tests.
#[inline(always)]
pub(super) fn portable_store_rows<const G: usize>(
    res: &[[f64; G]; 8],
    out: &mut [Row; W],
    o: usize,
) {
    for (i, r) in out[o..o + G].iter_mut().enumerate() {
        for c in 0..8 {
            r.0[c] = res[c][i];
        }
    }
}

/// The gather in plain code: the baseline and AVX2 paths, and the reference of the vector
/// paths in the tests.
#[inline(always)]
pub(super) fn portable<const F: usize, const K: usize, const G: usize>(
    table: &[[f64; F]],
    idx: &[u32; W],
    o: usize,
) -> [[f64; G]; K] {
    let n1 = table.len() - 1;
    let idx = &idx[o..o + G];
    let mut out = [[0.0; G]; K];
    for i in 0..G {
        let row = &table[(idx[i] as usize).min(n1)];
        for c in 0..K {
            out[c][i] = row[c];
        }
    }
    out
}

/// The vector code of the paths; each function takes its path's token (the CPU has the
/// features) and asserts its group size.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{rows, Avx2, Avx512, Pairs, Row, W};
    use std::arch::x86_64::*;

    /// `[e(0), …, e(N − 1)]` for `N` = 4 or 8, written out: with `std::array::from_fn` the
    /// intrinsics would sit in a closure that is not always inlined, and outside the
    /// target-feature function they compile to calls.
    #[rustfmt::skip]
    macro_rules! each {
        (4, |$j:ident| $e:expr) => {
            [{ let $j = 0; $e }, { let $j = 1; $e }, { let $j = 2; $e }, { let $j = 3; $e }]
        };
        (8, |$j:ident| $e:expr) => {
            [
                { let $j = 0; $e }, { let $j = 1; $e }, { let $j = 2; $e }, { let $j = 3; $e },
                { let $j = 4; $e }, { let $j = 5; $e }, { let $j = 6; $e }, { let $j = 7; $e },
            ]
        };
    }

    /// [`super::gather`] with AVX-512 (8 lanes): one hardware gather per field.
    #[inline(always)]
    pub(super) fn gather8<const F: usize, const K: usize, const G: usize>(
        _t: Avx512,
        table: &[[f64; F]],
        idx: &[u32; W],
        o: usize,
    ) -> [[f64; G]; K] {
        assert!(G == 8 && o + G <= W);
        assert!(!table.is_empty() && K <= F && table.len() * F <= i32::MAX as usize);
        let mut out = [[0.0; G]; K];
        // SAFETY: the token proves AVX-512F/VL and AVX2; every index is clamped to
        // `len − 1`, so element `idx·F + c` (c < K ≤ F) is inside `table` (the offsets fit
        // in i32: checked above); `idx[o..o + 8]` and each `out[c]` are 8 contiguous values
        // (unaligned load and store).
        unsafe {
            let v = _mm256_loadu_si256(idx.as_ptr().add(o) as *const __m256i);
            let v = _mm256_min_epu32(v, _mm256_set1_epi32((table.len() - 1) as i32));
            let off = _mm256_mullo_epi32(v, _mm256_set1_epi32(F as i32));
            let base = table.as_ptr() as *const f64;
            for c in 0..K {
                let g = _mm512_i32gather_pd::<8>(off, base.add(c));
                _mm512_storeu_pd(out[c].as_mut_ptr(), g);
            }
        }
        out
    }

    /// [`super::pairs`] with AVX2 (4 lanes).
    #[inline(always)]
    pub(super) fn pairs4<const G: usize>(
        t: Avx2,
        rec: &[[f64; 8]],
        vel: &[[f64; 3]],
        a: &[u32; W],
        b: &[u32; W],
        o: usize,
    ) -> Pairs<G> {
        assert!(G == 4 && o + G <= W);
        let (qa, qb) = (rows::<8, 4>(rec, a, o), rows::<8, 4>(rec, b, o));
        let (ua, ub) = (rows::<3, 4>(vel, a, o), rows::<3, 4>(vel, b, o));
        let z = [0.0; G];
        let mut p = Pairs {
            d: [z; 3],
            ra: z,
            rb: z,
            wa: [z; 3],
            wb: [z; 3],
            u: [z; 3],
        };
        // SAFETY: the token proves AVX2; each pointer comes from a reference to a record (8
        // f64, loads at offsets 0 and 4), to a velocity row (3 f64, masked load: the fourth
        // element is not accessed) or to a field of `p` (G = 4 f64); unaligned accesses.
        unsafe {
            let m = _mm256_setr_epi64x(-1, -1, -1, 0);
            let d = transpose4(
                t,
                each!(4, |j| {
                    _mm256_sub_pd(
                        _mm256_loadu_pd(qb[j].as_ptr()),
                        _mm256_loadu_pd(qa[j].as_ptr()),
                    )
                }),
            );
            let sa = transpose4(t, each!(4, |j| _mm256_loadu_pd(qa[j].as_ptr().add(4))));
            let sb = transpose4(t, each!(4, |j| _mm256_loadu_pd(qb[j].as_ptr().add(4))));
            let u = transpose4(
                t,
                each!(4, |j| {
                    _mm256_sub_pd(
                        _mm256_maskload_pd(ub[j].as_ptr(), m),
                        _mm256_maskload_pd(ua[j].as_ptr(), m),
                    )
                }),
            );
            for c in 0..3 {
                _mm256_storeu_pd(p.d[c].as_mut_ptr(), d[c]);
                _mm256_storeu_pd(p.wa[c].as_mut_ptr(), sa[c]);
                _mm256_storeu_pd(p.wb[c].as_mut_ptr(), sb[c]);
                _mm256_storeu_pd(p.u[c].as_mut_ptr(), u[c]);
            }
            _mm256_storeu_pd(p.ra.as_mut_ptr(), sa[3]);
            _mm256_storeu_pd(p.rb.as_mut_ptr(), sb[3]);
        }
        p
    }

    /// 8×8 transpose of eight rows of 8 values: register `c` of the result holds element
    /// `c` of each row (8 unpacks and 16 lane shuffles).
    #[inline(always)]
    fn transpose8(_t: Avx512, v: [__m512d; 8]) -> [__m512d; 8] {
        // SAFETY: the token proves AVX-512F; register operations only.
        unsafe {
            let t0 = _mm512_unpacklo_pd(v[0], v[1]);
            let t1 = _mm512_unpackhi_pd(v[0], v[1]);
            let t2 = _mm512_unpacklo_pd(v[2], v[3]);
            let t3 = _mm512_unpackhi_pd(v[2], v[3]);
            let t4 = _mm512_unpacklo_pd(v[4], v[5]);
            let t5 = _mm512_unpackhi_pd(v[4], v[5]);
            let t6 = _mm512_unpacklo_pd(v[6], v[7]);
            let t7 = _mm512_unpackhi_pd(v[6], v[7]);
            let u0 = _mm512_shuffle_f64x2::<0x88>(t0, t2);
            let u1 = _mm512_shuffle_f64x2::<0xDD>(t0, t2);
            let u2 = _mm512_shuffle_f64x2::<0x88>(t1, t3);
            let u3 = _mm512_shuffle_f64x2::<0xDD>(t1, t3);
            let u4 = _mm512_shuffle_f64x2::<0x88>(t4, t6);
            let u5 = _mm512_shuffle_f64x2::<0xDD>(t4, t6);
            let u6 = _mm512_shuffle_f64x2::<0x88>(t5, t7);
            let u7 = _mm512_shuffle_f64x2::<0xDD>(t5, t7);
            [
                _mm512_shuffle_f64x2::<0x88>(u0, u4),
                _mm512_shuffle_f64x2::<0x88>(u2, u6),
                _mm512_shuffle_f64x2::<0x88>(u1, u5),
                _mm512_shuffle_f64x2::<0x88>(u3, u7),
                _mm512_shuffle_f64x2::<0xDD>(u0, u4),
                _mm512_shuffle_f64x2::<0xDD>(u2, u6),
                _mm512_shuffle_f64x2::<0xDD>(u1, u5),
                _mm512_shuffle_f64x2::<0xDD>(u3, u7),
            ]
        }
    }

    /// [`super::records`] with AVX-512 (8 lanes).
    #[inline(always)]
    pub(super) fn records8<const G: usize>(
        t: Avx512,
        rec: &[[f64; 8]],
        idx: &[u32; W],
        o: usize,
    ) -> [[f64; G]; 8] {
        assert!(G == 8);
        let r = rows::<8, 8>(rec, idx, o);
        let mut out = [[0.0; G]; 8];
        // SAFETY: the token proves AVX-512F; each pointer comes from a reference to 8
        // contiguous f64 (a record, or an output field: G = 8); unaligned loads and stores.
        unsafe {
            let cols = transpose8(t, each!(8, |l| _mm512_loadu_pd(r[l].as_ptr())));
            for c in 0..8 {
                _mm512_storeu_pd(out[c].as_mut_ptr(), cols[c]);
            }
        }
        out
    }

    /// [`super::store_rows`] with AVX-512 (8 lanes).
    #[inline(always)]
    pub(super) fn store_rows8<const G: usize>(
        t: Avx512,
        res: &[[f64; G]; 8],
        out: &mut [Row; W],
        o: usize,
    ) {
        assert!(G == 8);
        let out = &mut out[o..o + G];
        // SAFETY: the token proves AVX-512F; each pointer comes from a reference to 8
        // contiguous f64 (a field of `res`, G = 8, or a row of `out`); unaligned loads and
        // stores.
        unsafe {
            let rows = transpose8(t, each!(8, |c| _mm512_loadu_pd(res[c].as_ptr())));
            for (r, v) in out.iter_mut().zip(rows) {
                _mm512_storeu_pd(r.0.as_mut_ptr(), v);
            }
        }
    }

    /// 4×4 transpose of four rows of 4 values: column `c` of the result holds element `c`
    /// of each row (4 unpacks and 4 lane permutes).
    #[inline(always)]
    fn transpose4(_t: Avx2, v: [__m256d; 4]) -> [__m256d; 4] {
        // SAFETY: the token proves AVX2; register operations only.
        unsafe {
            let t0 = _mm256_unpacklo_pd(v[0], v[1]);
            let t1 = _mm256_unpackhi_pd(v[0], v[1]);
            let t2 = _mm256_unpacklo_pd(v[2], v[3]);
            let t3 = _mm256_unpackhi_pd(v[2], v[3]);
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ]
        }
    }

    /// [`super::store_rows`] with AVX2 (4 lanes).
    #[inline(always)]
    pub(super) fn store_rows4<const G: usize>(
        t: Avx2,
        res: &[[f64; G]; 8],
        out: &mut [Row; W],
        o: usize,
    ) {
        assert!(G == 4);
        let out = &mut out[o..o + G];
        // SAFETY: the token proves AVX2; each load reads a field of `res` (G = 4 f64), each
        // store writes 4 of the 8 values of a row of `out` (offset 0 or 4); unaligned
        // accesses.
        unsafe {
            for h in 0..2 {
                let rows = transpose4(t, each!(4, |j| _mm256_loadu_pd(res[4 * h + j].as_ptr())));
                for (r, v) in out.iter_mut().zip(rows) {
                    _mm256_storeu_pd(r.0.as_mut_ptr().add(4 * h), v);
                }
            }
        }
    }
}
