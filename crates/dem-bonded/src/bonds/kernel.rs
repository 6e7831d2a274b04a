//! The lane kernel: [`Bonds::eval`] evaluates the blocks in parallel, each block's `W` bonds
//! lane-parallel without branches so the compiler issues SIMD instructions, compiled for each
//! path of [`saxum_core::simd`] (x86-64 baseline, AVX2+FMA, AVX-512) and run on the one
//! selected at run time, in groups of one vector register (4 lanes with AVX2, 8 with
//! AVX-512) whose particle data are transposed in registers (`lanes`).
//!
//! The law is evaluated in the branch-free form of the table of [`crate::bonds`]: the Coulomb
//! clip `|F_s| ≤ lim` applies to the frictional states (an intact bond at its limit breaks
//! instead). A frictional lane without compression (`F_n = 0`: erased, created in this step,
//! or moved apart) has its shear force set to zero by a select; the erase and creation
//! transitions of [`crate::law`] (`D > D_eq` erases, touching creates at `D_eq = D`) are
//! selects on `D_eq` and `tan`. A lane that breaks in this step, or slides, is finished by a
//! scalar fix-up (`fix_break`, `finish`) from the same intermediate values, so the result of
//! every bond is independent of the other lanes of its block, and bitwise identical to the
//! reference scalar law of [`crate::law::interact`] up to the sign of zero forces (checked by
//! a unit test).

use super::lanes::{self, group};
use super::{Block, Bonds, Row, LA, LB, RAD, W};
use crate::law::{
    add_scaled, cross, dot, lever_sum, next_contact, shear_alpha, shear_branches, shear_break,
    sub_cross, sub_scaled, tensile_break, Kin, Law, ShearIncrement, JUST_SHEAR, JUST_TENSILE, OPEN,
};
use rayon::prelude::*;
use saxum_core::simd::{self, Path, Selected};
use saxum_core::Vec3;

/// Minimum number of blocks per rayon task.
const MIN_BLOCKS: usize = 64;

impl Bonds {
    /// Evaluates every bond at the kinematics `k` (blocks in parallel; each bond's result
    /// depends only on its own data, so not on the split) on the SIMD path selected at run
    /// time ([`simd::select`]); returns the number that broke.
    ///
    /// # Panics
    /// When `k` does not describe the `n` particles given to [`Bonds::new`] (with angular
    /// velocities when `ROT`).
    pub fn eval<const ROT: bool>(&mut self, k: &Kin, law: &Law, dt: f64) -> u32 {
        self.eval_on::<ROT>(simd::select(), k, law, dt)
    }

    /// [`Bonds::eval`] on the SIMD path `path` (every path gives the same results bit for
    /// bit; the tests compare them).
    pub fn eval_on<const ROT: bool>(&mut self, path: Selected, k: &Kin, law: &Law, dt: f64) -> u32 {
        match path {
            Selected::Baseline(p) => {
                self.eval_path::<ROT, _, { group(simd::Level::Baseline) }>(p, k, law, dt)
            }
            Selected::Avx2(p) => {
                self.eval_path::<ROT, _, { group(simd::Level::Avx2) }>(p, k, law, dt)
            }
            Selected::Avx512(p) => {
                self.eval_path::<ROT, _, { group(simd::Level::Avx512) }>(p, k, law, dt)
            }
        }
    }

    /// [`Bonds::eval`] on path `P` in groups of `G` lanes; each block is evaluated in a
    /// function compiled with the path's target features.
    fn eval_path<const ROT: bool, P: Path, const G: usize>(
        &mut self,
        p: P,
        k: &Kin,
        law: &Law,
        dt: f64,
    ) -> u32 {
        let n = self.particles;
        assert!(
            k.pos.len() == n
                && k.vel.len() == n
                && k.radius.len() == n
                && k.rec.len() == n
                && (!ROT || k.angvel.len() == n),
            "kinematics do not match the bonded particle set"
        );
        let blocks = self
            .blocks
            .par_iter_mut()
            .zip(self.outs.par_chunks_exact_mut(W))
            .with_min_len(MIN_BLOCKS);
        match law.shear {
            ShearIncrement::AvoidRatcheting => blocks
                .map(|(blk, out)| {
                    p.vectorize(
                        #[inline(always)]
                        || eval_block::<ROT, true, P, G>(p, blk, out, k, law, dt),
                    )
                })
                .sum(),
            ShearIncrement::ContactPoint => blocks
                .map(|(blk, out)| {
                    p.vectorize(
                        #[inline(always)]
                        || eval_block::<ROT, false, P, G>(p, blk, out, k, law, dt),
                    )
                })
                .sum(),
        }
    }
}

/// Evaluates the `W` bonds of `blk` at the current kinematics `k`, writes their result rows
/// `out` and updates their state; returns the number of bonds that broke (marked
/// `JUST_TENSILE` / `JUST_SHEAR`). `ROT` includes the rotational terms, `AR` selects the
/// shear increment ([`ShearIncrement::AvoidRatcheting`] when true), `P` the SIMD path of
/// the lane loads and stores, `G` its group size. The caller ([`Bonds::eval`]) guarantees
/// that every index of `blk` is below the lengths of `k`.
#[inline(always)]
fn eval_block<const ROT: bool, const AR: bool, P: Path, const G: usize>(
    p: P,
    blk: &mut Block,
    out: &mut [Row],
    k: &Kin,
    law: &Law,
    dt: f64,
) -> u32 {
    let out: &mut [Row; W] = out.try_into().expect("W result rows per block");
    // Gather the particle data of the lanes ([`lanes`]). Every index is clamped to `n − 1`
    // there (a no-op: [`Bonds::new`] checked the indices, [`Bonds::eval`] the lengths), which
    // keeps the loads in bounds for any input without branches.
    let n = k.radius.len();
    if n == 0 {
        return 0;
    }
    let rec = &k.rec[..n];
    let vel: &[[f64; 3]] = &bytemuck::cast_slice(k.vel)[..n];
    let half_dt = 0.5 * dt;
    let ratio = law.ratio;
    let tan_res = law.tan_res;
    // Lanes that need the scalar finish: an intact bond that breaks, or a broken one that
    // slides (Coulomb clip). Their other intermediate values are recomputed there, with the
    // same helpers, instead of being stored for every lane.
    let mut rare = [false; W];
    // The lanes go in groups of `G` (one vector register): each group's particle data are
    // loaded and transposed right before its arithmetic, so that the transposed values stay
    // in registers instead of a round trip through the stack ([`lanes::pairs`] is called
    // twice per group; each call keeps only what its loop reads). First the centre distance
    // and normal of every lane, so the square roots and divisions of the groups issue back
    // to back and their latencies overlap; then the rest of the law.
    let mut gd = [0.0; W];
    let mut gn = [[0.0; W]; 3];
    // The shear-increment factor α (a division) issues with the square roots too.
    let mut galpha = [1.0; W];
    for o in (0..W).step_by(G) {
        let q = lanes::pairs::<P, G>(p, rec, vel, &blk.a, &blk.b, o);
        for i in 0..G {
            let (dist, n) = centre([q.d[0][i], q.d[1][i], q.d[2][i]]);
            gd[o + i] = dist;
            for c in 0..3 {
                gn[c][o + i] = n[c];
            }
            if AR {
                galpha[o + i] = shear_alpha(dist, q.ra[i], q.rb[i]);
            }
        }
    }
    for o in (0..W).step_by(G) {
        let q = lanes::pairs::<P, G>(p, rec, vel, &blk.a, &blk.b, o);
        let (wa, wb) = if ROT {
            (q.wa, q.wb)
        } else {
            ([[0.0; G]; 3], [[0.0; G]; 3])
        };
        // The group's results, field-major (row field `c` of lane `o + i` at `res[c][i]`),
        // stored as rows after the loop.
        let mut res = [[0.0; G]; 8];
        // Lane-parallel arithmetic: no indexing but by `i` (lane `o + i`), no branches but
        // selects; the vector helpers of [`crate::law`] round exactly as the scalar law does.
        for i in 0..G {
            let l = o + i;
            let (ra, rb) = (q.ra[i], q.rb[i]);
            let (dist, n) = (gd[l], [gn[0][l], gn[1][l], gn[2][l]]);
            let la = lever(dist, ra, rb);
            let lb = dist - la;
            // Rotate the stored shear force with the normal: fs −= fs × (n_old × n).
            let old = [blk.nrm[0][l], blk.nrm[1][l], blk.nrm[2][l]];
            let mut f = [blk.fs[0][l], blk.fs[1][l], blk.fs[2][l]];
            f = sub_cross(f, f, cross(old, n));
            if ROT {
                // Then by the mean spin about the normal.
                let sp = [
                    wa[0][i] + wb[0][i],
                    wa[1][i] + wb[1][i],
                    wa[2][i] + wb[2][i],
                ];
                let s = half_dt * dot(n, sp);
                f = sub_cross(f, f, [n[0] * s, n[1] * s, n[2] * s]);
            }
            // Remove the normal component.
            f = sub_scaled(f, n, dot(f, n));
            // Tangential relative velocity (ShearIncrement): α(v_b − v_a) − (c_a ω_a + c_b ω_b) × n.
            let (ca, cb) = shear_branches(AR, ra, rb, la, lb);
            let alpha = galpha[l];
            let mut u = [q.u[0][i] * alpha, q.u[1][i] * alpha, q.u[2][i] * alpha];
            if ROT {
                let e = [wa[0][i], wa[1][i], wa[2][i]];
                let w = [wb[0][i], wb[1][i], wb[2][i]];
                u = sub_cross(u, lever_sum(ca, e, cb, w), n);
            }
            let kn = blk.kn[l];
            let g = (ratio * kn) * dt;
            f = add_scaled(f, sub_scaled(u, n, dot(u, n)), g);
            // Normal force, strength limits.
            let (fnrm, lim) = normal_and_limit(blk, l, dist);
            let intact = blk.fmin[l] < 0.0;
            // Frictional lanes: erased when moved apart past D_eq, created anew on touching.
            let (d_new, t_new) = next_contact(blk.d_eq[l], blk.tanp[l], dist, ra + rb, tan_res);
            blk.d_eq[l] = if intact { blk.d_eq[l] } else { d_new };
            blk.tanp[l] = if intact { blk.tanp[l] } else { t_new };
            // Without compression a frictional lane carries no shear force (a NaN force
            // counts as none, as in the scalar law).
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let slack = !intact & !(fnrm > 0.0);
            let f = if slack { [0.0; 3] } else { f };
            let s2 = dot(f, f);
            let brk = intact & (tensile_break(fnrm, blk.ft[l]) | shear_break(s2, lim));
            // Coulomb slip of frictional lanes: rare, finished after the loop (keeps a square
            // root and a division per lane out of the common path).
            let over = !intact & (s2 > lim * lim);
            rare[l] = brk | over;
            let fo = sub_scaled(f, n, fnrm);
            for c in 0..3 {
                blk.fs[c][l] = f[c];
                blk.nrm[c][l] = n[c];
                res[c][i] = fo[c];
            }
            res[LA][i] = la;
            if ROT {
                let t = cross(n, f);
                for c in 0..3 {
                    res[4 + c][i] = t[c];
                }
                res[LB][i] = lb;
            }
        }
        lanes::store_rows(p, &res, out, o);
    }
    let mut any = false;
    for &x in &rare {
        any |= x;
    }
    if !any {
        return 0;
    }
    let mut broke = 0;
    for l in 0..W {
        if !rare[l] {
            continue;
        }
        // The lane's values as the loop computed them (same helpers, same inputs; `blk.fs`
        // and `blk.nrm` now hold the new shear force and normal).
        let (qa, qb) = (&rec[blk.a[l] as usize], &rec[blk.b[l] as usize]);
        let (ra, rb) = (qa[RAD], qb[RAD]);
        let d = [qb[0] - qa[0], qb[1] - qa[1], qb[2] - qa[2]];
        let (dist, _, _) = geometry(d, ra, rb);
        let (fnrm, lim) = normal_and_limit(blk, l, dist);
        let f = [blk.fs[0][l], blk.fs[1][l], blk.fs[2][l]];
        let s2 = dot(f, f);
        let n = Vec3::new(blk.nrm[0][l], blk.nrm[1][l], blk.nrm[2][l]);
        let ks = ratio * blk.kn[l];
        if blk.fmin[l] < 0.0 {
            // An intact bond that breaks.
            let tens = tensile_break(fnrm, blk.ft[l]);
            let trial = fnrm * fnrm / (2.0 * blk.kn[l]) + s2 / (2.0 * ks);
            fix_break::<ROT>(blk, &mut out[l], l, tens, n, fnrm, lim, s2, tan_res);
            let kept = if blk.d_eq[l] == OPEN {
                0.0
            } else {
                fnrm * fnrm / (2.0 * blk.kn[l]) + lim * lim / (2.0 * ks)
            };
            blk.released += trial - kept;
            broke += 1;
        } else {
            // A frictional lane sliding at its Coulomb limit.
            blk.slip += if lim > 0.0 {
                lim * (s2.sqrt() - lim) / ks
            } else {
                s2 / (2.0 * ks)
            };
            let sc = if lim > 0.0 { lim / s2.sqrt() } else { 0.0 };
            let fs = Vec3::new(f[0], f[1], f[2]) * sc;
            finish::<ROT>(blk, &mut out[l], l, fs, n, fnrm);
        }
    }
    broke
}

/// Centre distance `D`, unit normal `a → b` and lever arm `l_a = (D + R_a − R_b)/2` of a
/// pair from its centre vector `d = x_b − x_a`. The floor of `D²` only matters for padding
/// lanes (a = b), where it makes n = 0.
#[inline(always)]
fn geometry(d: [f64; 3], ra: f64, rb: f64) -> (f64, [f64; 3], f64) {
    let (dist, n) = centre(d);
    (dist, n, lever(dist, ra, rb))
}

/// Centre distance `D` and unit normal `d/D` of the centre vector `d`.
#[inline(always)]
fn centre(d: [f64; 3]) -> (f64, [f64; 3]) {
    let d2 = dot(d, d);
    let dist = if d2 > f64::MIN_POSITIVE {
        d2
    } else {
        f64::MIN_POSITIVE
    }
    .sqrt();
    let inv = dist.recip();
    let n = [d[0] * inv, d[1] * inv, d[2] * inv];
    (dist, n)
}

/// Lever arm `l_a = (D + R_a − R_b)/2`.
#[inline(always)]
fn lever(dist: f64, ra: f64, rb: f64) -> f64 {
    0.5 * (dist + ra - rb)
}

/// Normal force `max(k_n(D_eq − D), f_min)` of lane `l` at distance `dist` and its shear
/// limit `f_c + F_n·tan`.
#[inline(always)]
fn normal_and_limit(blk: &Block, l: usize, dist: f64) -> (f64, f64) {
    let fe = blk.kn[l] * (blk.d_eq[l] - dist);
    let fmin = blk.fmin[l];
    let fnrm = if fe > fmin { fe } else { fmin };
    (fnrm, blk.fc[l] + fnrm * blk.tanp[l])
}

/// Writes the final shear force `fs` of lane `l` and its result row `out`: force
/// `fs − n·F_n`, `t = n × fs` (same operations as the lane loop; the lever arms are already
/// there).
#[inline]
fn finish<const ROT: bool>(blk: &mut Block, out: &mut Row, l: usize, fs: Vec3, n: Vec3, fnrm: f64) {
    let (fa, na) = ([fs.x, fs.y, fs.z], [n.x, n.y, n.z]);
    let f = sub_scaled(fa, na, fnrm);
    for c in 0..3 {
        blk.fs[c][l] = fs[c];
        out.0[c] = f[c];
    }
    if ROT {
        out.0[4..7].copy_from_slice(&cross(na, fa));
    }
}

/// Lane `l` broke in this step, in tension (`tensile`) or in shear, at normal force `fnrm`
/// with shear limit `lim` and the shear force of the loop (`|F_s|² = s2`, in `blk.fs`): as in
/// [`crate::law::interact`], a tensile break and a shear break in tension erase it (no force
/// in this step); a shear break in compression keeps `D_eq` and `tan φ`, the shear force
/// clipped to `lim`. Its constants switch to the frictional rows of the table of
/// [`crate::bonds`].
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn fix_break<const ROT: bool>(
    blk: &mut Block,
    out: &mut Row,
    l: usize,
    tensile: bool,
    n: Vec3,
    fnrm: f64,
    lim: f64,
    s2: f64,
    tan_res: f64,
) {
    blk.state[l] = if tensile { JUST_TENSILE } else { JUST_SHEAR };
    blk.fmin[l] = 0.0;
    blk.ft[l] = f64::INFINITY;
    blk.fc[l] = 0.0;
    let (fs, f_n) = if tensile || fnrm < 0.0 {
        blk.d_eq[l] = OPEN;
        blk.tanp[l] = tan_res;
        (Vec3::zeros(), 0.0)
    } else {
        let fs = Vec3::new(blk.fs[0][l], blk.fs[1][l], blk.fs[2][l]);
        (fs * (lim / s2.sqrt()), fnrm)
    };
    finish::<ROT>(blk, out, l, fs, n, f_n);
}
