//! Blocked structure-of-arrays storage of the bonds and contacts, and the vectorised kernel
//! that evaluates them.
//!
//! The physics is the bonded law of [`crate::law`] (Scholtès & Donzé 2013, seed 001 eqs 2–5,
//! as in Yade's JCFpm): normal spring `F_n = k_n(D_eq − D)`, incremental shear force rotated
//! with the contact (Yade `ScGeom::rotate`), tension limit `t·A_int`, Mohr–Coulomb shear limit
//! `c·A_int + F_n·tan φ`; broken bonds are frictional and compression-only. This module only
//! changes how it is evaluated: the bonds (fixed at setup, sorted by their first sphere) are
//! stored in blocks of [`W`] lanes ([`Block`]), each field a `[f64; W]` array, and
//! [`Bonds::eval`] evaluates one block at a time lane-parallel without branches (the lane
//! kernel, `bonds/kernel.rs`, and its `unsafe` particle loads and result stores,
//! `bonds/lanes.rs`). Each bond's results go to one 64-byte [`Row`], which the per-particle
//! sums of [`crate::incidence`] read whole.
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
//! so that `F_n = max(k_n(D_eq − D), f_min)` and `lim = f_c + F_n·tan` cover every state and
//! the kernel needs no branch on it.
//!
//! [`OPEN`]: crate::law::OPEN

use crate::law::{Inter, Par, BROKEN_SHEAR, BROKEN_TENSILE, JUST_SHEAR, JUST_TENSILE};
use rayon::prelude::*;
use saxum_core::Vec3;

pub use crate::law::{Rec, RAD};

mod kernel;
mod lanes;
#[cfg(test)]
mod tests;

/// Lanes per block: two AVX-512 groups or four AVX2 groups of the kernel (the square roots
/// and divisions of the groups overlap).
pub const W: usize = 16;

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
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
#[repr(C, align(64))]
pub struct Block {
    /// First sphere (slot).
    pub a: [u32; W],
    /// Second sphere (slot).
    pub b: [u32; W],
    /// Equilibrium distance (m), [`OPEN`](crate::law::OPEN) while erased.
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
    /// Energy dissipated by Coulomb slip of the block's lanes so far (J), summed in lane
    /// order: `F_lim·(|F_s,trial| − F_lim)/k_s` per sliding lane and step (the limit times the
    /// slip), `|F_s,trial|²/(2k_s)` where the limit is 0 (an open contact's spring released).
    pub slip: f64,
    /// Elastic energy released by the block's bond breaks so far (J): the energy
    /// `F_n²/(2k_n) + |F_s|²/(2k_s)` of the trial state of the breaking step minus that of
    /// the state it keeps (0 when erased).
    pub released: f64,
}

/// The results of one interaction in the last evaluation, one cache line:
/// `[f_x, f_y, f_z, l_a, t_x, t_y, t_z, l_b]`, the force on `a` (N; `−f` acts on `b`), the
/// lever arms `l_a`, `l_b` (m) and `t = n × F_s` (N; zero without rotation), so that the
/// torques are `l_a·t` on `a` and `l_b·t` on `b`. The per-particle sums of
/// [`crate::incidence`] read a row with two 256-bit loads.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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
    slip: 0.0,
    released: 0.0,
};

/// All bonds of a specimen, in blocks (bond `k` is lane `k % W` of block `k / W`), and their
/// results (row `k`). The lanes of the last block after the last bond are padding lanes.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Bonds {
    /// The bond state.
    pub blocks: Vec<Block>,
    /// The per-bond results of the last evaluation (`W` rows per block; the rows of padding
    /// lanes are not read).
    pub outs: Vec<Row>,
    len: usize,
    particles: usize,
}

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

    /// Stores frictional contacts `inters` (state [`crate::law::CONTACT`]; `d_eq`, friction
    /// and shear state carried over, `d_eq =` [`OPEN`](crate::law::OPEN) for a new one) with
    /// the constants of the frictional rows of the table of the module docs.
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

    /// Energy dissipated by slip and released by breaks in all blocks so far (J), summed in
    /// block order: `(slip, released)`.
    pub fn dissipation(&self) -> (f64, f64) {
        self.blocks
            .iter()
            .fold((0.0, 0.0), |(s, r), b| (s + b.slip, r + b.released))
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
