//! The blocked kernel against the scalar reference law, and the lane helpers against their
//! plain-code twins.

use super::lanes::{self, group};
use super::*;
use crate::law::{
    interact, First, Inter, Kin, Law, ShearIncrement, BROKEN_SHEAR, BROKEN_TENSILE, CONTACT,
    INTACT, JUST_SHEAR, JUST_TENSILE, OPEN,
};
use saxum_core::rng::unit;
use saxum_core::simd::{Level, Path, Selected};
use saxum_core::Vec3;

/// Number of pair kinds of [`check`].
const KINDS: usize = 9;

/// The blocked kernel against the scalar reference law on random pairs in every state:
/// intact; intact breaking in tension, in shear in compression and in shear in tension;
/// contacts loaded (sliding or not) and moved apart past their reference; erased pairs
/// touching (created anew) and separated; bonds broken in shear still in compression; with
/// and without rotation, for both shear increments, over two evaluations (the second sees
/// the transitions of the first). Same forces, torques, shear state, normals, references,
/// friction and state codes, bit for bit (up to the sign of zero), on the SIMD path `path`.
fn check<const ROT: bool>(shear: ShearIncrement, path: Selected) {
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
        let broke = bonds.eval_on::<ROT>(path, &kin, &law, dt);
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

/// On every SIMD path this CPU supports, the lane gathers, pair loads and row stores equal
/// the plain code, and clamp indices past the table's end.
#[test]
fn lane_gathers_and_row_stores_match_plain_code_and_clamp() {
    for level in Level::all_supported() {
        match Selected::of(level).expect("supported") {
            Selected::Baseline(p) => lanes_on::<_, { group(Level::Baseline) }>(p),
            Selected::Avx2(p) => lanes_on::<_, { group(Level::Avx2) }>(p),
            Selected::Avx512(p) => lanes_on::<_, { group(Level::Avx512) }>(p),
        }
    }
}

fn lanes_on<P: Path, const G: usize>(path: P) {
    let table: Vec<[f64; 8]> = (0..37)
        .map(|i| std::array::from_fn(|c| unit(5, 1, i as u64, c as u64) - 0.5))
        .collect();
    let vel: Vec<[f64; 3]> = table.iter().map(|r| [r[0], r[1], r[2]]).collect();
    for t in 0..50u64 {
        // Indices anywhere in the table, and past its end (clamped to the last record).
        let idx: [u32; W] = std::array::from_fn(|l| (unit(9, 2, t, l as u64) * 45.0) as u32);
        for o in (0..W).step_by(G) {
            let g: [[f64; G]; 7] = lanes::gather(path, &table, &idx, o);
            let p: [[f64; G]; 7] = lanes::portable(&table, &idx, o);
            let gv: [[f64; G]; 3] = lanes::gather(path, &vel, &idx, o);
            let pv: [[f64; G]; 3] = lanes::portable(&vel, &idx, o);
            assert_eq!(g, p);
            assert_eq!(gv, pv);
            let r: [[f64; G]; 8] = lanes::records(path, &table, &idx, o);
            let pr: [[f64; G]; 8] = lanes::portable(&table, &idx, o);
            assert_eq!(r, pr);
            // Pairs of records against the plain gathers and differences.
            let jdx: [u32; W] = std::array::from_fn(|l| idx[(l + 3) % W] / 2);
            let q: lanes::Pairs<G> = lanes::pairs(path, &table, &vel, &idx, &jdx, o);
            assert_eq!(q, lanes::composed_pairs(path, &table, &vel, &idx, &jdx, o));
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
            lanes::store_rows(path, &pr, &mut rows, o);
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

/// [`check`] on every SIMD path this CPU supports.
#[test]
fn blocked_kernel_matches_scalar_law() {
    for level in Level::all_supported() {
        let path = Selected::of(level).expect("supported");
        for shear in [
            ShearIncrement::AvoidRatcheting,
            ShearIncrement::ContactPoint,
        ] {
            check::<false>(shear, path);
            check::<true>(shear, path);
        }
    }
}
