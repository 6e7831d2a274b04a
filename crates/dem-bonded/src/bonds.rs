//! Blocked structure-of-arrays storage of the bonds and the vectorised bond kernel.
//!
//! The physics is the bonded law of [`crate::law`] (Scholtès & Donzé 2013, seed 001 eqs 2–5,
//! as in Yade's JCFpm): normal spring `F_n = k_n(D_eq − D)`, incremental shear force rotated
//! with the contact (Yade `ScGeom::rotate`), tension limit `t·A_int`, Mohr–Coulomb shear limit
//! `c·A_int + F_n·tan φ`; broken bonds are frictional and compression-only. This module only
//! changes how it is evaluated: the bonds (fixed at setup, sorted by their first sphere) are
//! stored in blocks of [`W`] lanes, each field a `[f64; W]` array, and one block is evaluated
//! lane-parallel without branches so the compiler issues SIMD instructions (AVX2/AVX-512 with
//! `target-cpu=native`), in groups of one vector register (4 lanes with AVX2, 8 with AVX-512)
//! whose particle data are transposed in registers. Each bond's results go to one 64-byte
//! [`Row`], which the per-particle sums of [`crate::incidence`] read whole.
//!
//! Branch-free form of the law. Each bond carries, besides `k_n` and `D_eq`, a lower bound
//! `f_min` of the normal force, the cohesive limit `f_c` and the friction coefficient:
//!
//! | state                          | `D_eq`          | `f_min` | `f_t`  | `f_c` | `tan`     |
//! |--------------------------------|-----------------|---------|--------|-------|-----------|
//! | intact                         | initial `D`     | −∞      | `t·A`  | `c·A` | `tan φ`   |
//! | broken in shear, not erased    | initial `D`     | 0       | +∞     | 0     | `tan φ`   |
//! | contact                        | `D` at creation | 0       | +∞     | 0     | `tan φ_r` |
//! | erased                         | [`OPEN`] (−∞)   | 0       | +∞     | 0     | `tan φ_r` |
//!
//! so that `F_n = max(k_n(D_eq − D), f_min)` and `lim = f_c + F_n·tan` cover every state; the
//! Coulomb clip `|F_s| ≤ lim` applies to the frictional states (an intact bond at its limit
//! breaks instead). A frictional lane without compression (`F_n = 0`: erased, created in
//! this step, or moved apart) has its shear force set to zero by a select; the erase and
//! creation transitions of [`crate::law`] (`D > D_eq` erases, touching creates at `D_eq = D`)
//! are selects on `D_eq` and `tan`. A lane that breaks in this step, or slides, is finished
//! by a scalar fix-up (`fix_break`, `finish`) from the same intermediate values, so the result
//! of every bond is independent of the other lanes of its block, and bitwise identical to the
//! reference scalar law of [`crate::law::interact`] up to the sign of zero forces (checked by
//! a unit test).

use crate::law::{
    add_scaled, cross, dot, lever_sum, next_contact, shear_alpha, shear_branches, shear_break,
    sub_cross, sub_scaled, tensile_break, Inter, Kin, Law, Par, ShearIncrement, BROKEN_SHEAR,
    BROKEN_TENSILE, JUST_SHEAR, JUST_TENSILE, OPEN,
};
use lanes::G;
use rayon::prelude::*;
use saxum_core::Vec3;

/// Lanes per block.
#[cfg(saxum_avx512)]
pub const W: usize = 8;
/// Lanes per block.
#[cfg(not(saxum_avx512))]
pub const W: usize = 16;

/// What the kernel reads of one particle, packed in one cache line: position (3), a zero,
/// angular velocity (3, zero without rotation), radius (index [`RAD`]). Gathering one record
/// per lane costs a single load where separate arrays cost seven. The zero makes the first
/// half of the difference of two records the centre vector `x_b − x_a` (and 0), the second
/// half holds the spin and the radius, which the kernel needs per sphere.
pub type Rec = [f64; 8];

/// Index of the radius in a [`Rec`].
pub const RAD: usize = 7;

/// Packs particle `i`'s record.
#[inline(always)]
pub fn record(pos: &Vec3, radius: f64, angvel: Option<&Vec3>) -> Rec {
    let w = angvel.copied().unwrap_or_else(Vec3::zeros);
    [pos.x, pos.y, pos.z, 0.0, w.x, w.y, w.z, radius]
}

/// Packs the records of all particles into `out` (angular velocities empty without
/// rotation).
pub fn fill_records(pos: &[Vec3], radius: &[f64], angvel: &[Vec3], out: &mut Vec<Rec>) {
    out.resize(pos.len(), [0.0; 8]);
    out.par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(i, r)| *r = record(&pos[i], radius[i], angvel.get(i)));
}

/// State code of a padding lane (no bond).
pub const DEAD: u8 = 7;

/// `W` bonds, field by field.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub struct Block {
    /// First sphere (slot).
    pub a: [u32; W],
    /// Second sphere (slot).
    pub b: [u32; W],
    /// Equilibrium distance (m), [`OPEN`] while erased.
    pub d_eq: [f64; W],
    /// k_n (N/m).
    pub kn: [f64; W],
    /// Tensile limit `t·A_int` (N; 0: none), +∞ once broken.
    pub ft: [f64; W],
    /// Cohesive part of the shear limit `c·A_int` (N), 0 once broken.
    pub fc: [f64; W],
    /// Friction coefficient of the shear limit (`tan φ` of bonds, `tan φ_res` of contacts).
    pub tanp: [f64; W],
    /// Lower bound of the normal force: −∞ intact, 0 broken (compression only).
    pub fmin: [f64; W],
    /// Shear force on `a` (N), components.
    pub fs: [[f64; W]; 3],
    /// Unit normal `a → b` of the last evaluation, components.
    pub nrm: [[f64; W]; 3],
    /// State code ([`crate::law::INTACT`], [`BROKEN_TENSILE`], ..., [`DEAD`]).
    pub state: [u8; W],
}

/// The results of one interaction in the last evaluation, one cache line:
/// `[f_x, f_y, f_z, l_a, t_x, t_y, t_z, l_b]`, the force on `a` (N; `−f` acts on `b`), the
/// lever arms `l_a`, `l_b` (m) and `t = n × F_s` (N; zero without rotation), so that the
/// torques are `l_a·t` on `a` and `l_b·t` on `b`. The per-particle sums of
/// [`crate::incidence`] read a row with two 256-bit loads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub struct Row(pub [f64; 8]);

/// Index of `l_a` in a [`Row`] (the force is before it).
pub const LA: usize = 3;
/// Index of `l_b` in a [`Row`] (`t` is before it, from index 4).
pub const LB: usize = 7;

const DEAD_BLOCK: Block = Block {
    a: [0; W],
    b: [0; W],
    d_eq: [0.0; W],
    kn: [0.0; W],
    ft: [f64::INFINITY; W],
    fc: [0.0; W],
    tanp: [0.0; W],
    fmin: [0.0; W],
    fs: [[0.0; W]; 3],
    nrm: [[0.0; W]; 3],
    state: [DEAD; W],
};

/// All bonds of a specimen, in blocks (bond `k` is lane `k % W` of block `k / W`), and their
/// results (row `k`). The lanes of the last block after the last bond are padding lanes.
#[derive(Debug, Clone, Default)]
pub struct Bonds {
    /// The bond state.
    pub blocks: Vec<Block>,
    /// The per-bond results of the last evaluation (`W` rows per block; the rows of padding
    /// lanes are not read).
    pub outs: Vec<Row>,
    len: usize,
    particles: usize,
}

/// Minimum number of blocks per rayon task.
const MIN_BLOCKS: usize = 64;

impl Bonds {
    /// Stores `inters` (all [`crate::law::INTACT`]) with their constants `par`, between spheres
    /// of a set of `n` particles.
    ///
    /// # Panics
    /// When a sphere index is not below `n` (the kernel relies on it).
    pub fn new(inters: &[Inter], par: &[Par], n: usize) -> Bonds {
        assert!(
            inters
                .iter()
                .all(|it| (it.a as usize) < n && (it.b as usize) < n),
            "bond between spheres outside the particle set"
        );
        let nb = inters.len().div_ceil(W);
        let mut blocks = vec![DEAD_BLOCK; nb];
        for (k, (it, p)) in inters.iter().zip(par).enumerate() {
            let (blk, l) = (&mut blocks[k / W], k % W);
            blk.a[l] = it.a;
            blk.b[l] = it.b;
            blk.d_eq[l] = it.d_eq;
            blk.kn[l] = p.kn;
            blk.ft[l] = p.ft;
            blk.fc[l] = p.fc;
            blk.tanp[l] = it.tan;
            blk.fmin[l] = f64::NEG_INFINITY;
            for c in 0..3 {
                blk.fs[c][l] = it.fs[c];
                blk.nrm[c][l] = it.nrm[c];
            }
            blk.state[l] = it.state;
        }
        Bonds {
            blocks,
            outs: vec![Row::default(); nb * W],
            len: inters.len(),
            particles: n,
        }
    }

    /// Evaluates every bond at the kinematics `k` (blocks in parallel; each bond's result
    /// depends only on its own data, so not on the split); returns the number that broke.
    ///
    /// # Panics
    /// When `k` does not describe the `n` particles given to [`Bonds::new`] (with angular
    /// velocities when `ROT`).
    pub fn eval<const ROT: bool>(&mut self, k: &Kin, law: &Law, dt: f64) -> u32 {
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
                .map(|(blk, out)| eval_block::<ROT, true>(blk, out, k, law, dt))
                .sum(),
            ShearIncrement::ContactPoint => blocks
                .map(|(blk, out)| eval_block::<ROT, false>(blk, out, k, law, dt))
                .sum(),
        }
    }

    /// Stores frictional contacts `inters` (state [`crate::law::CONTACT`]; `d_eq`, friction
    /// and shear state carried over, `d_eq =` [`OPEN`] for a new one) with the constants of
    /// the frictional rows of the table above.
    ///
    /// # Panics
    /// When a sphere index is not below `n`.
    pub fn contacts(inters: &[Inter], par: &[Par], n: usize) -> Bonds {
        let mut c = Bonds::new(inters, par, n);
        for k in 0..inters.len() {
            let (blk, l) = (&mut c.blocks[k / W], k % W);
            blk.fmin[l] = 0.0;
            blk.ft[l] = f64::INFINITY;
            blk.fc[l] = 0.0;
        }
        c
    }

    /// Empty storage (no interactions) for a set of `n` particles.
    pub fn empty(n: usize) -> Bonds {
        Bonds {
            blocks: Vec::new(),
            outs: Vec::new(),
            len: 0,
            particles: n,
        }
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True without bonds.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Bond `k` as an [`Inter`] record (for inspection).
    pub fn get(&self, k: usize) -> Inter {
        let (blk, l) = (&self.blocks[k / W], k % W);
        Inter {
            a: blk.a[l],
            b: blk.b[l],
            d_eq: blk.d_eq[l],
            fs: Vec3::new(blk.fs[0][l], blk.fs[1][l], blk.fs[2][l]),
            nrm: Vec3::new(blk.nrm[0][l], blk.nrm[1][l], blk.nrm[2][l]),
            state: blk.state[l],
            tan: blk.tanp[l],
        }
    }

    /// Spheres `(a, b)` of bond `k`.
    #[inline]
    pub fn pair(&self, k: usize) -> (usize, usize) {
        let (blk, l) = (&self.blocks[k / W], k % W);
        (blk.a[l] as usize, blk.b[l] as usize)
    }

    /// State code of bond `k`.
    #[inline]
    pub fn state(&self, k: usize) -> u8 {
        self.blocks[k / W].state[k % W]
    }

    /// Turns a `JUST_*` state of bond `k` into the permanent broken state; returns the mode
    /// code it had (`JUST_TENSILE`, `JUST_SHEAR`) or `None`.
    pub fn settle(&mut self, k: usize) -> Option<u8> {
        let s = &mut self.blocks[k / W].state[k % W];
        match *s {
            JUST_TENSILE => {
                *s = BROKEN_TENSILE;
                Some(JUST_TENSILE)
            }
            JUST_SHEAR => {
                *s = BROKEN_SHEAR;
                Some(JUST_SHEAR)
            }
            _ => None,
        }
    }

    /// Force on `a` of bond `k` in the last evaluation (N).
    #[inline]
    pub fn force(&self, k: usize) -> Vec3 {
        let r = &self.outs[k].0;
        Vec3::new(r[0], r[1], r[2])
    }

    /// Torques on `a` and on `b` of bond `k` in the last evaluation (N·m): `l_a·t`, `l_b·t`.
    #[inline]
    pub fn torques(&self, k: usize) -> (Vec3, Vec3) {
        let r = &self.outs[k].0;
        let t = Vec3::new(r[4], r[5], r[6]);
        (t * r[LA], t * r[LB])
    }

    /// The result rows of the interactions, row `k` for interaction `k`.
    pub fn rows(&self) -> &[Row] {
        &self.outs[..self.len]
    }
}

/// Evaluates the `W` bonds of `blk` at the current kinematics `k`, writes their result rows
/// `out` and updates their state; returns the number of bonds that broke (marked
/// `JUST_TENSILE` / `JUST_SHEAR`). `ROT` includes the rotational terms, `AR` selects the
/// shear increment ([`ShearIncrement::AvoidRatcheting`] when true). The caller
/// ([`Bonds::eval`]) guarantees that every index of `blk` is below the lengths of `k`.
#[inline(always)]
fn eval_block<const ROT: bool, const AR: bool>(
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
        let q = lanes::pairs(rec, vel, &blk.a, &blk.b, o);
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
        let q = lanes::pairs(rec, vel, &blk.a, &blk.b, o);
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
        lanes::store_rows(&res, out, o);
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
        if blk.fmin[l] < 0.0 {
            // An intact bond that breaks.
            let tens = tensile_break(fnrm, blk.ft[l]);
            fix_break::<ROT>(blk, &mut out[l], l, tens, n, fnrm, lim, s2, tan_res);
            broke += 1;
        } else {
            // A frictional lane sliding at its Coulomb limit.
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
/// clipped to `lim`. Its constants switch to the frictional rows of the table above.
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

/// Lane gathers and stores: field `c` of record `idx[o + i]` of a table into lane `i` of a
/// group of [`G`] lanes starting at lane `o` of a block, and a group's results back into
/// rows. With AVX-512 a group is the whole block (8 lanes): the particle records are loaded
/// whole (one 512-bit load per lane, then an 8×8 transpose) and the velocities with one
/// hardware gather per component (the gathers cut the kernel by 11–20% at 10k spheres, the
/// record transposes another 3–4%, on Intel). With AVX2 a group is 4 lanes (`lanes::pairs`): two
/// 256-bit loads per record and one masked load per velocity row, the differences taken on
/// whole rows, then 4×4 transposes (Zen 3's hardware gathers are slower than plain loads).
/// The `unsafe` of the bonded kernel is here: the indices are clamped into the table inside,
/// so the functions are safe for any input, and their results equal the plain-code paths
/// ([`lanes::portable`], [`lanes::composed_pairs`], [`lanes::portable_store_rows`]; unit
/// test).
#[allow(unsafe_code)]
mod lanes {
    use super::{Row, W};
    #[cfg(saxum_avx512)]
    const _: () = assert!(W == 8, "the gathers fill one 512-bit register of f64");
    const _: () = assert!(W.is_multiple_of(G));

    /// Lanes per group: one vector register of f64.
    #[cfg(saxum_avx512)]
    pub const G: usize = 8;
    /// Lanes per group: one vector register of f64.
    #[cfg(not(saxum_avx512))]
    pub const G: usize = 4;

    /// The rows `table[min(idx[o + i], len − 1)]` of the group's lanes. Panics on an empty
    /// table or when `o + G > W`.
    #[cfg(any(saxum_avx512, saxum_avx2))]
    #[inline(always)]
    fn rows<'a, const F: usize>(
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
    pub fn gather<const F: usize, const K: usize>(
        table: &[[f64; F]],
        idx: &[u32; W],
        o: usize,
    ) -> [[f64; G]; K] {
        assert!(!table.is_empty() && K <= F && table.len() * F <= i32::MAX as usize);
        assert!(o + G <= W);
        imp::<F, K>(table, idx, o)
    }

    #[cfg(saxum_avx512)]
    #[inline(always)]
    fn imp<const F: usize, const K: usize>(
        table: &[[f64; F]],
        idx: &[u32; W],
        _o: usize,
    ) -> [[f64; G]; K] {
        use std::arch::x86_64::*;
        let mut out = [[0.0; G]; K];
        // SAFETY: every index is clamped to `len − 1`, so element `idx·F + c` (c < K ≤ F) is
        // inside `table` (the offsets fit in i32: checked by the caller); `idx` and each
        // `out[c]` are 8 contiguous values (unaligned load and store). A group is the whole
        // block (G = W), so `o` = 0.
        unsafe {
            let v = _mm256_loadu_si256(idx.as_ptr() as *const __m256i);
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

    /// What the kernel needs of the two spheres of a group's lanes, field-major.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Pairs {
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
    /// lane-wise differences: the path without AVX2 and with AVX-512, and the reference of
    /// the AVX2 path in the tests.
    #[cfg_attr(saxum_avx2, allow(dead_code))]
    #[inline(always)]
    pub(super) fn composed_pairs(
        rec: &[[f64; 8]],
        vel: &[[f64; 3]],
        a: &[u32; W],
        b: &[u32; W],
        o: usize,
    ) -> Pairs {
        let (ga, gb) = (records(rec, a, o), records(rec, b, o));
        let (va, vb) = (gather::<3, 3>(vel, a, o), gather::<3, 3>(vel, b, o));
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

    #[cfg(not(saxum_avx2))]
    pub(super) use composed_pairs as pairs;

    /// [`Pairs`] with AVX2: the differences are taken on whole rows before the transposes
    /// (the first record halves give `x_b − x_a` and 0, the velocity rows `v_b − v_a`), so a
    /// group needs four 4×4 transposes instead of six; the same subtractions, so the same
    /// values bit for bit.
    #[cfg(saxum_avx2)]
    #[inline(always)]
    pub fn pairs(
        rec: &[[f64; 8]],
        vel: &[[f64; 3]],
        a: &[u32; W],
        b: &[u32; W],
        o: usize,
    ) -> Pairs {
        use std::arch::x86_64::*;
        assert!(o + G <= W);
        let (qa, qb) = (rows(rec, a, o), rows(rec, b, o));
        let (ua, ub) = (rows(vel, a, o), rows(vel, b, o));
        let z = [0.0; G];
        let mut p = Pairs {
            d: [z; 3],
            ra: z,
            rb: z,
            wa: [z; 3],
            wb: [z; 3],
            u: [z; 3],
        };
        // SAFETY: AVX2 is enabled (cfg); each pointer comes from a reference to a record (8
        // f64, loads at offsets 0 and 4), to a velocity row (3 f64, masked load: the fourth
        // element is not accessed) or to a field of `p` (4 f64); unaligned accesses.
        unsafe {
            let m = _mm256_setr_epi64x(-1, -1, -1, 0);
            let d = transpose4(std::array::from_fn(|j| {
                _mm256_sub_pd(
                    _mm256_loadu_pd(qb[j].as_ptr()),
                    _mm256_loadu_pd(qa[j].as_ptr()),
                )
            }));
            let sa = transpose4(std::array::from_fn(|j| {
                _mm256_loadu_pd(qa[j].as_ptr().add(4))
            }));
            let sb = transpose4(std::array::from_fn(|j| {
                _mm256_loadu_pd(qb[j].as_ptr().add(4))
            }));
            let u = transpose4(std::array::from_fn(|j| {
                _mm256_sub_pd(
                    _mm256_maskload_pd(ub[j].as_ptr(), m),
                    _mm256_maskload_pd(ua[j].as_ptr(), m),
                )
            }));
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
    #[cfg(saxum_avx512)]
    #[inline(always)]
    fn transpose8(v: [std::arch::x86_64::__m512d; 8]) -> [std::arch::x86_64::__m512d; 8] {
        use std::arch::x86_64::*;
        // SAFETY: AVX-512 is enabled (cfg); register operations only.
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

    /// The whole records `rec[min(idx[l], len − 1)]`, field-major: one 512-bit load per lane
    /// and an 8×8 transpose instead of a gather per field.
    #[cfg(saxum_avx512)]
    #[inline(always)]
    pub fn records(rec: &[[f64; 8]], idx: &[u32; W], o: usize) -> [[f64; G]; 8] {
        use std::arch::x86_64::*;
        let r = rows(rec, idx, o);
        let mut out = [[0.0; G]; 8];
        // SAFETY: each pointer comes from a reference to 8 contiguous f64 (a record, or an
        // output field); unaligned loads and stores.
        unsafe {
            let cols = transpose8(std::array::from_fn(|l| _mm512_loadu_pd(r[l].as_ptr())));
            for c in 0..8 {
                _mm512_storeu_pd(out[c].as_mut_ptr(), cols[c]);
            }
        }
        out
    }

    /// Stores a group's field-major results `res` as the rows `out[o..o + G]`
    /// (`res[c][i]` → `out[o + i][c]`): one 8×8 transpose.
    #[cfg(saxum_avx512)]
    #[inline(always)]
    pub fn store_rows(res: &[[f64; G]; 8], out: &mut [Row; W], o: usize) {
        use std::arch::x86_64::*;
        let out = &mut out[o..o + G];
        // SAFETY: each pointer comes from a reference to 8 contiguous f64 (a field of `res`,
        // or a row of `out`); unaligned loads and stores.
        unsafe {
            let rows = transpose8(std::array::from_fn(|c| _mm512_loadu_pd(res[c].as_ptr())));
            for (r, v) in out.iter_mut().zip(rows) {
                _mm512_storeu_pd(r.0.as_mut_ptr(), v);
            }
        }
    }

    /// 4×4 transpose of four rows of 4 values: column `c` of the result holds element `c`
    /// of each row (4 unpacks and 4 lane permutes).
    #[cfg(saxum_avx2)]
    #[inline(always)]
    fn transpose4(v: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
        use std::arch::x86_64::*;
        // SAFETY: AVX2 is enabled (cfg); register operations only.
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

    /// Stores a group's field-major results `res` as the rows `out[o..o + G]`
    /// (`res[c][i]` → `out[o + i][c]`) with AVX2: one 4×4 transpose per half row.
    #[cfg(saxum_avx2)]
    #[inline(always)]
    pub fn store_rows(res: &[[f64; G]; 8], out: &mut [Row; W], o: usize) {
        use std::arch::x86_64::*;
        let out = &mut out[o..o + G];
        // SAFETY: AVX2 is enabled (cfg); each load reads a field of `res` (4 f64), each store
        // writes 4 of the 8 values of a row of `out` (offset 0 or 4); unaligned accesses.
        unsafe {
            for h in 0..2 {
                let rows = transpose4(std::array::from_fn(|j| {
                    _mm256_loadu_pd(res[4 * h + j].as_ptr())
                }));
                for (r, v) in out.iter_mut().zip(rows) {
                    _mm256_storeu_pd(r.0.as_mut_ptr().add(4 * h), v);
                }
            }
        }
    }

    /// Stores the group's results as rows (plain code): the path without AVX2, and the
    /// reference of the vector paths in the tests.
    #[cfg_attr(any(saxum_avx512, saxum_avx2), allow(dead_code))]
    #[inline(always)]
    pub(super) fn portable_store_rows(res: &[[f64; G]; 8], out: &mut [Row; W], o: usize) {
        for (i, r) in out[o..o + G].iter_mut().enumerate() {
            for c in 0..8 {
                r.0[c] = res[c][i];
            }
        }
    }

    #[cfg(not(any(saxum_avx512, saxum_avx2)))]
    pub(super) use portable_store_rows as store_rows;

    /// The whole records `rec[min(idx[o + i], len − 1)]`, field-major (plain code; with
    /// AVX2 only the reference of [`pairs`] in the tests).
    #[cfg(not(saxum_avx512))]
    #[cfg_attr(saxum_avx2, allow(dead_code))]
    #[inline(always)]
    pub fn records(rec: &[[f64; 8]], idx: &[u32; W], o: usize) -> [[f64; G]; 8] {
        gather(rec, idx, o)
    }

    #[cfg(not(saxum_avx512))]
    use portable as imp;

    /// The same gather in plain code: the path without AVX-512 (with AVX2 only for the
    /// reference of [`pairs`]), and the reference of the vector paths in the tests.
    #[cfg_attr(any(saxum_avx512, saxum_avx2), allow(dead_code))]
    #[inline(always)]
    pub(super) fn portable<const F: usize, const K: usize>(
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{interact, First, BROKEN_SHEAR, BROKEN_TENSILE, CONTACT, INTACT};
    use saxum_core::rng::unit;

    /// Number of pair kinds of [`check`].
    const KINDS: usize = 9;

    /// The blocked kernel against the scalar reference law on random pairs in every state:
    /// intact; intact breaking in tension, in shear in compression and in shear in tension;
    /// contacts loaded (sliding or not) and moved apart past their reference; erased pairs
    /// touching (created anew) and separated; bonds broken in shear still in compression; with
    /// and without rotation, for both shear increments, over two evaluations (the second sees
    /// the transitions of the first). Same forces, torques, shear state, normals, references,
    /// friction and state codes, bit for bit (up to the sign of zero).
    fn check<const ROT: bool>(shear: ShearIncrement) {
        let law = Law {
            young: 16e9,
            ratio: 0.5,
            tensile: 3e6,
            cohesion: 30e6,
            tan_phi: 0.5,
            tan_res: 0.3,
            shear,
        };
        let n = 2 * 5 * KINDS;
        let u = |i: usize, k: u64| unit(3, 7, i as u64, k);
        let mut pos = Vec::new();
        let mut vel = Vec::new();
        let mut ang = Vec::new();
        let mut rad = Vec::new();
        let mut inters = Vec::new();
        let mut par = Vec::new();
        for j in 0..n / 2 {
            let (ra, rb) = (1e-3 * (1.0 + u(j, 0)), 1e-3 * (1.0 + u(j, 1)));
            let rsum = ra + rb;
            let dir = Vec3::new(u(j, 2) - 0.5, u(j, 3) - 0.5, u(j, 4) - 0.5).normalize();
            let kind = j % KINDS;
            // Reference distance, state, friction and current distance of each regime.
            let gap = 1.0 + 0.02 * (u(j, 5) - 0.5);
            let (d_eq, state, tan, dist) = match kind {
                0 => (
                    rsum * gap,
                    INTACT,
                    law.tan_phi,
                    rsum * gap * (1.0 + 1e-5 * (u(j, 6) - 0.5)),
                ),
                1 => (rsum * 0.97, INTACT, law.tan_phi, rsum * 0.97 * 1.002),
                2 => (rsum * gap, INTACT, law.tan_phi, rsum * gap * (1.0 - 1e-4)),
                3 => (rsum * gap, INTACT, law.tan_phi, rsum * gap * (1.0 + 2e-5)),
                4 => (rsum * 0.999, CONTACT, law.tan_res, rsum * 0.98),
                5 => (rsum * 0.99, CONTACT, law.tan_res, rsum * 0.995),
                6 => (OPEN, BROKEN_TENSILE, law.tan_res, rsum * 0.99),
                7 => (OPEN, CONTACT, law.tan_res, rsum * 1.03),
                _ => (rsum * 1.1, BROKEN_SHEAR, law.tan_phi, rsum * 1.09),
            };
            let x0 = Vec3::new(u(j, 7), u(j, 8), u(j, 9));
            pos.push(x0);
            pos.push(x0 + dir * dist);
            let sv = if kind == 2 || kind == 3 { 1.0 } else { 1e-2 };
            for _ in 0..2 {
                let i = vel.len();
                vel.push(Vec3::new(u(i, 10) - 0.5, u(i, 11) - 0.5, u(i, 12) - 0.5) * sv);
                ang.push(Vec3::new(u(i, 13) - 0.5, u(i, 14) - 0.5, u(i, 15) - 0.5) * 10.0);
            }
            rad.push(ra);
            rad.push(rb);
            let p = law.par(ra, rb);
            let old_n = (dir + Vec3::new(1e-3, -2e-3, 5e-4)).normalize();
            let mut fs = Vec3::new(u(j, 16) - 0.5, u(j, 17) - 0.5, u(j, 18) - 0.5) * p.fc;
            fs -= old_n * fs.dot(&old_n);
            if kind == 2 {
                fs *= 1.05 * (p.fc + 1e-4 * d_eq * p.kn * law.tan_phi) / fs.norm();
            }
            if kind == 3 {
                fs *= 1.05 * p.fc / fs.norm();
            }
            if kind == 4 || kind == 8 {
                // Around the Coulomb limit: some slide, some stick.
                let f_n = p.kn * (d_eq - dist);
                fs *= (0.5 + u(j, 19)) * f_n * tan / fs.norm();
            }
            let (a, b) = (2 * j as u32, 2 * j as u32 + 1);
            inters.push(Inter {
                a,
                b,
                d_eq,
                fs: if d_eq == OPEN { Vec3::zeros() } else { fs },
                nrm: old_n,
                state,
                tan,
            });
            par.push(p);
        }
        let mut bonds = Bonds::new(&inters, &par, n);
        // The frictional rows of the table, as the solver sets them.
        for (j, it) in inters.iter().enumerate() {
            if it.state != INTACT {
                let (blk, l) = (&mut bonds.blocks[j / W], j % W);
                blk.fmin[l] = 0.0;
                blk.ft[l] = f64::INFINITY;
                blk.fc[l] = 0.0;
            }
        }
        let angvel = if ROT { ang.clone() } else { Vec::new() };
        let mut rec = Vec::new();
        fill_records(&pos, &rad, &angvel, &mut rec);
        let kin = Kin {
            pos: &pos,
            vel: &vel,
            angvel: &angvel,
            radius: &rad,
            rec: &rec,
        };
        let dt = 1e-7;
        let mut seen = [[0usize; KINDS]; 2];
        for pass in 0..2 {
            let broke = bonds.eval::<ROT>(&kin, &law, dt);
            let mut broke_ref = 0;
            for (j, it) in inters.iter_mut().enumerate() {
                let a = it.a as usize;
                let fa = First {
                    pos: pos[a],
                    vel: vel[a],
                    angvel: if ROT { ang[a] } else { Vec3::zeros() },
                    radius: rad[a],
                };
                let e = interact::<ROT>(it, &par[j], &fa, &kin, &law, dt);
                broke_ref += e.broke;
                let got = bonds.get(j);
                let kind = j % KINDS;
                assert_eq!(got.state, it.state, "bond {j} (kind {kind}) state");
                assert_eq!(
                    got.d_eq.to_bits(),
                    it.d_eq.to_bits(),
                    "bond {j} (kind {kind}) d_eq"
                );
                assert_eq!(got.tan, it.tan, "bond {j} (kind {kind}) friction");
                let same = |x: Vec3, y: Vec3, what: &str| {
                    for c in 0..3 {
                        assert!(
                            x[c] == y[c],
                            "bond {j} (kind {kind}) {what}: {x:?} vs {y:?}"
                        );
                    }
                };
                same(got.fs, it.fs, "shear force");
                same(got.nrm, it.nrm, "normal");
                same(bonds.force(j), e.f, "force");
                let (ta, tb) = bonds.torques(j);
                if ROT {
                    same(ta, e.t * e.la, "torque a");
                    same(tb, e.t * e.lb, "torque b");
                }
                if e.f != Vec3::zeros() || e.broke > 0 {
                    seen[pass][kind] += 1;
                }
            }
            assert_eq!(broke, broke_ref);
            if pass == 0 {
                let states: Vec<u8> = (0..inters.len()).map(|j| bonds.state(j)).collect();
                assert!(
                    states.contains(&JUST_TENSILE) && states.contains(&JUST_SHEAR),
                    "{states:?}"
                );
                for k in 0..inters.len() {
                    bonds.settle(k);
                    let it = &mut inters[k];
                    it.state = bonds.state(k);
                }
            }
        }
        // Every regime was exercised in the first pass: breaks (1–3), loaded frictional
        // pairs (4, 8) carry force; pairs moved apart (5), created in this step (6) and
        // separated (7) carry none.
        let s = seen[0];
        assert!(
            s[0] > 0 && s[1] > 0 && s[2] > 0 && s[3] > 0 && s[4] > 0 && s[8] > 0,
            "{s:?}"
        );
        assert_eq!((s[5], s[6], s[7]), (0, 0, 0), "{s:?}");
    }

    #[test]
    fn lane_gathers_and_row_stores_match_plain_code_and_clamp() {
        let table: Vec<[f64; 8]> = (0..37)
            .map(|i| std::array::from_fn(|c| unit(5, 1, i as u64, c as u64) - 0.5))
            .collect();
        let vel: Vec<[f64; 3]> = table.iter().map(|r| [r[0], r[1], r[2]]).collect();
        for t in 0..50u64 {
            // Indices anywhere in the table, and past its end (clamped to the last record).
            let idx: [u32; W] = std::array::from_fn(|l| (unit(9, 2, t, l as u64) * 45.0) as u32);
            for o in (0..W).step_by(G) {
                let g: [[f64; G]; 7] = lanes::gather(&table, &idx, o);
                let p: [[f64; G]; 7] = lanes::portable(&table, &idx, o);
                let gv: [[f64; G]; 3] = lanes::gather(&vel, &idx, o);
                let pv: [[f64; G]; 3] = lanes::portable(&vel, &idx, o);
                assert_eq!(g, p);
                assert_eq!(gv, pv);
                let r: [[f64; G]; 8] = lanes::records(&table, &idx, o);
                let pr: [[f64; G]; 8] = lanes::portable(&table, &idx, o);
                assert_eq!(r, pr);
                // Pairs of records against the plain gathers and differences.
                let jdx: [u32; W] = std::array::from_fn(|l| idx[(l + 3) % W] / 2);
                let q = lanes::pairs(&table, &vel, &idx, &jdx, o);
                assert_eq!(q, lanes::composed_pairs(&table, &vel, &idx, &jdx, o));
                let pj: [[f64; G]; 8] = lanes::portable(&table, &jdx, o);
                let pvj: [[f64; G]; 3] = lanes::portable(&vel, &jdx, o);
                for i in 0..G {
                    for c in 0..3 {
                        assert_eq!(q.d[c][i].to_bits(), (pj[c][i] - pr[c][i]).to_bits());
                        assert_eq!(q.u[c][i].to_bits(), (pvj[c][i] - pv[c][i]).to_bits());
                        assert_eq!(q.wa[c][i], pr[4 + c][i]);
                        assert_eq!(q.wb[c][i], pj[4 + c][i]);
                    }
                    assert_eq!((q.ra[i], q.rb[i]), (pr[RAD][i], pj[RAD][i]));
                }
                // Results stored back as rows: the group's rows only.
                let mut rows = [Row([7.0; 8]); W];
                let mut plain = rows;
                lanes::store_rows(&pr, &mut rows, o);
                lanes::portable_store_rows(&pr, &mut plain, o);
                assert_eq!(rows, plain);
                for (l, r) in rows.iter().enumerate() {
                    if (o..o + G).contains(&l) {
                        let j = (idx[l] as usize).min(36);
                        assert_eq!(r.0, table[j]);
                    } else {
                        assert_eq!(r.0, [7.0; 8]);
                    }
                }
                for i in 0..G {
                    let j = (idx[o + i] as usize).min(36);
                    assert_eq!(g[3][i], table[j][3]);
                    assert_eq!(gv[2][i], vel[j][2]);
                }
            }
        }
    }

    #[test]
    fn blocked_kernel_matches_scalar_law() {
        for shear in [
            ShearIncrement::AvoidRatcheting,
            ShearIncrement::ContactPoint,
        ] {
            check::<false>(shear);
            check::<true>(shear);
        }
    }
}
