//! Verification cases with two spheres (REFERENCE §5): normal stiffness, tensile and shear
//! strength, rigid-rotation objectivity, frictional contacts.

mod common;
use common::*;
use saxum_core::scene::{EffectConfig, Interaction};
use saxum_core::{Boundary, CrackMode, Solver, Vec3};
use saxum_dem::DemSolver;

const R: f64 = 0.01;

fn pair(gap: f64, range: f64, rotation: bool) -> DemSolver {
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + gap, 0.0, 0.0)],
        vec![R, R],
    );
    let eff = if rotation {
        vec![EffectConfig::Rotation]
    } else {
        vec![]
    };
    DemSolver::new(&sp, 3000.0, &table2(Interaction::Range(range)), &eff, 1).unwrap()
}

/// Slots of original ids 0 and 1.
fn slots(s: &DemSolver) -> (usize, usize) {
    (s.particles().slot_of(0), s.particles().slot_of(1))
}

fn set_pos(s: &mut DemSolver, id: u32, x: Vec3) {
    let k = s.particles().slot_of(id);
    s.particles_mut().pos[k] = x;
}

#[test]
fn normal_force_is_kn_times_un() {
    let mut s = pair(0.0, 1.01, false);
    assert_eq!(s.bonds_initial(), 1);
    let kn = s.law().kn(R, R);
    assert!((kn - 16e9 * R).abs() < 1e-6 * kn);
    let d_eq = s.interactions()[0].d_eq;
    let mut b = Boundary::default();
    for un in [1e-3 * R, 1e-6 * R, -2e-7 * R, 0.02 * R] {
        set_pos(&mut s, 1, Vec3::new(d_eq - un, 0.0, 0.0));
        s.compute_forces(1e-9, &mut b);
        let (a, bb) = slots(&s);
        let p = s.particles();
        let un_geom = d_eq - (p.pos[bb] - p.pos[a]).norm();
        let f = s.normal_force(0);
        let want = kn * un_geom;
        assert!(
            (f - want).abs() <= 1e-12 * want.abs(),
            "un {un}: {f} vs {want}"
        );
        // Force on sphere 0 points away from 1 in compression.
        let f0 = p.force[p.slot_of(0)];
        assert!((f0.x + want).abs() <= 1e-12 * want.abs());
        assert_eq!(f0.x + p.force[p.slot_of(1)].x, 0.0);
    }
}

#[test]
fn tensile_break_exactly_at_t_area() {
    let mut s = pair(0.0, 1.01, false);
    let kn = s.law().kn(R, R);
    let limit = 10e6 * std::f64::consts::PI * R * R;
    let d_eq = s.interactions()[0].d_eq;
    let u_break = limit / kn;
    let mut b = Boundary::default();
    let mut u = 0.0;
    let mut largest = 0.0f64;
    let mut steps = 0;
    while s.cracks().is_empty() {
        // Quasi-static approach: halve the remaining distance, never less than 1e-13·u_break.
        u += (0.5 * (u_break - u)).max(1e-13 * u_break);
        set_pos(&mut s, 1, Vec3::new(d_eq + u, 0.0, 0.0));
        s.compute_forces(1e-9, &mut b);
        if s.cracks().is_empty() {
            largest = largest.max(-s.normal_force(0));
        }
        steps += 1;
        assert!(steps < 200);
    }
    assert!(largest < limit);
    assert!(
        (limit - largest) / limit <= 1e-9,
        "largest {largest} vs {limit}"
    );
    let c = s.cracks()[0];
    assert_eq!(c.mode, CrackMode::Tensile);
    assert_eq!(c.ids, [0, 1]);
    assert!((c.area - std::f64::consts::PI * R * R).abs() < 1e-18);
    assert!((c.normal[0].abs() - 1.0).abs() < 1e-12);
    // Broken and separated: no tension left.
    assert_eq!(s.normal_force(0), 0.0);
    assert_eq!(s.bonds_intact(), 0);
    assert_eq!(s.stats().bonds_intact, 0);
    let mut dmg = Vec::new();
    s.damage(&mut dmg);
    assert_eq!(dmg, vec![1.0, 1.0]);
}

/// Sphere 1 moves on a circle around sphere 0 (distance held, so F_n is held) with a
/// tangential velocity; the step length is adapted so |F_s| approaches the limit finely.
#[test]
fn shear_break_at_cohesion_plus_friction() {
    let mut s = pair(0.0, 1.01, false);
    let kn = s.law().kn(R, R);
    let ks = 0.5 * kn;
    let d_eq = s.interactions()[0].d_eq;
    let un = 1e-4 * R;
    let dist = d_eq - un;
    let fn_held = kn * un;
    let area = std::f64::consts::PI * R * R;
    let limit = 100e6 * area + fn_held * 1f64.to_radians().tan();
    let mut b = Boundary::default();
    set_pos(&mut s, 1, Vec3::new(dist, 0.0, 0.0));
    s.compute_forces(1e-9, &mut b);
    let v = 1.0;
    let mut theta = 0.0f64;
    let mut largest = 0.0f64;
    let mut fn_seen = 0.0;
    let mut n = 0;
    while s.cracks().is_empty() {
        let fs = s.shear_force(0).norm();
        let dt = ((limit - fs) * 0.5).max(1e-11 * limit) / (ks * v);
        theta += v * dt / dist;
        let k1 = s.particles().slot_of(1);
        let x = Vec3::new(theta.cos(), theta.sin(), 0.0) * dist;
        s.particles_mut().pos[k1] = x;
        s.particles_mut().vel[k1] = Vec3::new(-theta.sin(), theta.cos(), 0.0) * v;
        s.compute_forces(dt, &mut b);
        if s.cracks().is_empty() {
            largest = largest.max(s.shear_force(0).norm());
            fn_seen = s.normal_force(0);
        }
        n += 1;
        assert!(n < 500);
    }
    assert!((fn_seen - fn_held).abs() < 1e-9 * fn_held);
    assert!(largest < limit);
    assert!((limit - largest) / limit < 1e-8, "{largest} vs {limit}");
    assert_eq!(s.cracks()[0].mode, CrackMode::Shear);
    // Now a frictional contact: compressive, shear clipped to F_n tan φ_res.
    let fs = s.shear_force(0).norm();
    let fnc = s.normal_force(0);
    let touch = kn * (2.0 * R - dist);
    assert!((fnc - touch).abs() < 1e-9 * touch.abs().max(1e-30) || (fnc == 0.0 && touch <= 0.0));
    assert!(fs <= fnc.max(0.0) * 1f64.to_radians().tan() * (1.0 + 1e-12));
}

/// Rigid rotation of a pre-loaded bonded pair (positions, velocities and spins together):
/// the normal force is unchanged, the shear force keeps its magnitude and turns with the pair.
#[test]
fn rigid_rotation_produces_no_force() {
    for preload in [false, true] {
        let mut s = pair(0.2 * R, 1.2, true);
        assert_eq!(s.bonds_initial(), 1);
        let mut b = Boundary::default();
        let (a, bb) = slots(&s);
        let d_eq = s.interactions()[0].d_eq;
        if preload {
            // Compress and shear the bond a little.
            s.particles_mut().pos[bb] = Vec3::new(d_eq * (1.0 - 1e-4), 0.0, 0.0);
            s.particles_mut().vel[bb] = Vec3::new(0.0, 0.3, 0.1);
            s.compute_forces(1e-7, &mut b);
            s.particles_mut().vel[bb] = Vec3::zeros();
        }
        let fn0 = s.normal_force(0);
        let fs0 = s.shear_force(0);
        let x0 = [s.particles().pos[a], s.particles().pos[bb]];
        let c = (x0[0] + x0[1]) * 0.5;
        let omega = Vec3::new(0.3, 0.5, 1.0).normalize() * 100.0;
        let dt = 1e-6; // 1e-4 rad per step
        let steps = 1000;
        for k in 1..=steps {
            let rot = nalgebra::Rotation3::new(omega * (k as f64 * dt));
            for (slot, x) in [(a, x0[0]), (bb, x0[1])] {
                let xr = c + rot * (x - c);
                let p = s.particles_mut();
                p.pos[slot] = xr;
                p.vel[slot] = omega.cross(&(xr - c));
                p.angvel[slot] = omega;
            }
            s.compute_forces(dt, &mut b);
        }
        let rot = nalgebra::Rotation3::new(omega * (steps as f64 * dt));
        let scale = s.law().kn(R, R) * 1e-4 * d_eq;
        assert!(
            (s.normal_force(0) - fn0).abs() <= 1e-9 * scale,
            "Fn changed"
        );
        let fs = s.shear_force(0);
        if preload {
            assert!(fs0.norm() > 0.0);
            let rel = (fs - rot * fs0).norm() / fs0.norm();
            assert!(rel < 1e-4, "shear force did not turn with the pair: {rel}");
            assert!((fs.norm() - fs0.norm()).abs() / fs0.norm() < 1e-4);
        } else {
            assert!(
                fs.norm() <= 1e-9 * scale,
                "rigid rotation made shear force {fs:?}"
            );
            assert!(s.particles().force[a].norm() <= 1e-9 * scale);
        }
    }
}

/// Unbonded spheres: compression only, Coulomb slip at F_n tan φ_res, never a crack.
#[test]
fn new_contact_is_compression_only_and_slips() {
    let mut cfg = table2(Interaction::Range(1.0));
    cfg.residual_friction_deg = Some(30.0);
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + 0.1 * R, 0.0, 0.0)],
        vec![R, R],
    );
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, &[], 1).unwrap();
    assert_eq!(s.bonds_initial(), 0);
    let kn = s.law().kn(R, R);
    let mut b = Boundary::default();
    // Overlap: repulsive kn·(2R − D).
    let dist = 2.0 * R - 1e-4 * R;
    set_pos(&mut s, 1, Vec3::new(dist, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.interactions().len(), 1, "one new contact");
    let k = 0;
    let want = kn * (2.0 * R - dist);
    assert!((s.normal_force(k) - want).abs() < 1e-6 * want);
    assert_eq!(s.stats().contacts, 1);
    // Separation: no tension.
    set_pos(&mut s, 1, Vec3::new(2.0 * R + 1e-5 * R, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
    assert_eq!(s.particles().force[0], Vec3::zeros());
    // Back in contact, then slide on a circle: |F_s| saturates at F_n tan 30°.
    let mut theta = 0.0f64;
    let v = 1.0;
    let dt = 1e-7;
    let mut fmax = 0.0f64;
    for _ in 0..2000 {
        theta += v * dt / dist;
        let k1 = s.particles().slot_of(1);
        let p = s.particles_mut();
        p.pos[k1] = Vec3::new(theta.cos(), theta.sin(), 0.0) * dist;
        p.vel[k1] = Vec3::new(-theta.sin(), theta.cos(), 0.0) * v;
        s.update_neighbours();
        s.compute_forces(dt, &mut b);
        fmax = fmax.max(s.shear_force(0).norm());
    }
    let lim = want * 30f64.to_radians().tan();
    assert!((fmax - lim).abs() <= 1e-9 * lim, "{fmax} vs {lim}");
    assert!((s.shear_force(0).norm() - lim).abs() <= 1e-9 * lim);
    assert!(s.cracks().is_empty());
}

#[test]
fn compressed_sphere_has_negative_diagonal_stress() {
    let mut s = pair(0.0, 1.01, false);
    let d_eq = s.interactions()[0].d_eq;
    set_pos(&mut s, 1, Vec3::new(d_eq * (1.0 - 1e-4), 0.0, 0.0));
    s.compute_forces(1e-9, &mut Boundary::default());
    let mut st = Vec::new();
    s.stress(&mut st);
    for m in &st {
        assert!(m[(0, 0)] < 0.0);
        assert!(m[(1, 1)].abs() < 1e-9 * m[(0, 0)].abs());
    }
    let mut links = Vec::new();
    s.links(&mut links);
    assert_eq!(links.len(), 1);
    assert!(!links[0].broken);
}

#[test]
fn gpd_effects_are_rejected_by_name() {
    let sp = specimen(vec![Vec3::zeros()], vec![R]);
    let cfg = table2(Interaction::Range(1.0));
    let e = DemSolver::new(&sp, 3000.0, &cfg, &[EffectConfig::KernelCorrection], 0)
        .err()
        .unwrap();
    assert!(e.to_string().contains("KernelCorrection"), "{e}");
    let e = DemSolver::new(
        &sp,
        3000.0,
        &cfg,
        &[EffectConfig::ArtificialStress {
            epsilon: 0.3,
            n: 4.0,
        }],
        0,
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("ArtificialStress"), "{e}");
    let s = DemSolver::new(&sp, 3000.0, &cfg, &[], 0).unwrap();
    assert!(
        !s.particles().has_rotation(),
        "no rotational arrays without Rotation"
    );
    assert!(s.effect_names().is_empty());
}
