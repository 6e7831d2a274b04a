//! Verification cases with two spheres (REFERENCE §5): normal stiffness, tensile and shear
//! strength, rigid-rotation objectivity, frictional contacts.

mod common;
use common::*;
use saxum_core::effect::entry as ef;
use saxum_core::effects::{Gravity, ViscousDamping};
use saxum_core::EffectParams;
use saxum_core::{Boundary, CrackMode, Solver, Vec3};
use saxum_dem::config::{Interaction, ShearIncrement};
use saxum_dem::effects::{DampingForm, LocalDamping, Rotation};
use saxum_dem::DemSolver;

const R: f64 = 0.01;

fn pair(gap: f64, range: f64, rotation: bool) -> DemSolver {
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + gap, 0.0, 0.0)],
        vec![R, R],
    );
    let eff = if rotation { vec![ef(Rotation)] } else { vec![] };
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
    // Broken in compression (Yade): the bond keeps D_eq and tan φ, its shear force clipped
    // to the limit it broke at, the cohesion gone from the next step on.
    let fs = s.shear_force(0).norm();
    let fnc = s.normal_force(0);
    assert!((fnc - fn_held).abs() < 1e-9 * fn_held, "{fnc} vs {fn_held}");
    let lim_break = 100e6 * area + fnc * 1f64.to_radians().tan();
    assert!(
        (fs - lim_break).abs() <= 1e-9 * lim_break,
        "{fs} vs {lim_break}"
    );
    let it = s.interactions()[0];
    assert_eq!(it.d_eq, d_eq);
    assert_eq!(it.tan, 1f64.to_radians().tan());
    s.compute_forces(1e-9, &mut b);
    let fric = s.normal_force(0) * 1f64.to_radians().tan();
    assert!(s.shear_force(0).norm() <= fric * (1.0 + 1e-12));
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
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, saxum_core::effect::NONE, 1).unwrap();
    assert_eq!(s.bonds_initial(), 0);
    let kn = s.law().kn(R, R);
    let mut b = Boundary::default();
    // First touching step: the contact is created at zero force, D_eq = D (Yade's initD).
    let touch = 2.0 * R - 1e-7 * R;
    set_pos(&mut s, 1, Vec3::new(touch, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.interactions().len(), 1, "one new contact");
    assert_eq!(s.normal_force(0), 0.0);
    assert_eq!(s.interactions()[0].d_eq, touch);
    // Overlap: repulsive kn·(D_eq − D).
    let dist = 2.0 * R - 1e-4 * R;
    set_pos(&mut s, 1, Vec3::new(dist, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    let k = 0;
    let want = kn * (touch - dist);
    assert!((s.normal_force(k) - want).abs() < 1e-6 * want);
    assert_eq!(s.stats().contacts, 1);
    // Separation: no tension.
    set_pos(&mut s, 1, Vec3::new(2.0 * R + 1e-5 * R, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
    assert_eq!(s.particles().force[0], Vec3::zeros());
    // Back in contact (created anew at the first touching step), then slide on a circle:
    // |F_s| saturates at F_n tan 30°.
    set_pos(&mut s, 1, Vec3::new(touch, 0.0, 0.0));
    s.update_neighbours();
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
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

/// An effect owned by another method (a type the DEM does not register).
#[derive(Debug)]
struct OtherMethods;

impl EffectParams for OtherMethods {
    fn name(&self) -> &'static str {
        "OtherMethods"
    }
    fn kind(&self) -> saxum_core::EffectKind<'_> {
        saxum_core::EffectKind::Method(self)
    }
}

#[test]
fn effects_of_other_methods_are_rejected_by_name() {
    let sp = specimen(vec![Vec3::zeros()], vec![R]);
    let cfg = table2(Interaction::Range(1.0));
    let e = DemSolver::new(&sp, 3000.0, &cfg, &[ef(OtherMethods)], 0)
        .err()
        .unwrap();
    assert!(
        e.to_string()
            .contains("effect OtherMethods does not apply to the dem method"),
        "{e}"
    );
    assert!(!saxum_dem::effects::accepts(&OtherMethods));
    assert!(saxum_dem::effects::accepts(&Rotation));
    assert!(saxum_dem::effects::accepts(&Gravity { g: [0.0; 3] }));
    let s = DemSolver::new(&sp, 3000.0, &cfg, saxum_core::effect::NONE, 0).unwrap();
    assert!(
        !s.particles().has_rotation(),
        "no rotational arrays without Rotation"
    );
    assert!(s.active_effects().is_empty());
    let s = DemSolver::new(
        &sp,
        3000.0,
        &cfg,
        &[
            ef(Rotation),
            ef(LocalDamping {
                lambda: 0.4,
                form: DampingForm::StepVelocity,
            }),
            ef(ViscousDamping { ratio: 0.1 }),
        ],
        0,
    )
    .unwrap();
    let listed: Vec<String> = s
        .active_effects()
        .iter()
        .map(|e| format!("{}: {}", e.name, e.placement))
        .collect();
    assert_eq!(
        listed,
        [
            "Rotation: state: rotational degrees of freedom",
            "LocalDamping: stage PostForce (fused with the second half kick)",
            "ViscousDamping: stage PostForce",
        ]
    );
}

/// Issue 19, point 1 (Yade erases a bond broken in tension; the collider recreates the pair
/// as a new contact at zero force): an overlapping bonded pair (D_eq < 2R, as in packings
/// compacted by radius growth) pulled past its tensile limit while still overlapping carries
/// no normal force in the step of the break nor in the step after it; then it is a contact
/// whose reference is the distance of that step.
#[test]
fn overlapping_bond_broken_in_tension_carries_no_force_after_the_break() {
    let mut s = pair(-0.04 * R, 1.01, false);
    assert_eq!(s.bonds_initial(), 1);
    let kn = s.law().kn(R, R);
    let d_eq = s.interactions()[0].d_eq;
    assert!(d_eq < 1.97 * R);
    let limit = 10e6 * std::f64::consts::PI * R * R;
    let mut b = Boundary::default();
    // Beyond the tensile limit, still overlapping by ~3.9% of R.
    let d1 = d_eq + 1.01 * limit / kn;
    assert!(d1 < 2.0 * R);
    set_pos(&mut s, 1, Vec3::new(d1, 0.0, 0.0));
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.cracks().len(), 1);
    assert_eq!(s.cracks()[0].mode, CrackMode::Tensile);
    assert_eq!(s.normal_force(0), 0.0, "step of the break");
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.normal_force(0), 0.0, "step after the break");
    assert_eq!(s.particles().force[0], Vec3::zeros());
    assert_eq!(s.interactions()[0].d_eq, d1);
    // Pushed back by δ: kn·δ, not kn·(2R − D).
    let delta = 1e-5 * R;
    set_pos(&mut s, 1, Vec3::new(d1 - delta, 0.0, 0.0));
    s.compute_forces(1e-9, &mut b);
    let want = kn * (d1 - (d1 - delta));
    assert!((s.normal_force(0) - want).abs() <= 1e-6 * want);
    assert!(s.normal_force(0) < 0.01 * kn * (2.0 * R - d1));
    // Moved apart past its reference: erased (no force), created anew when touching.
    set_pos(&mut s, 1, Vec3::new(d1 + delta, 0.0, 0.0));
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
    assert_eq!(s.interactions()[0].d_eq, f64::NEG_INFINITY);
    s.compute_forces(1e-9, &mut b);
    assert_eq!(s.interactions()[0].d_eq, d1 + delta);
    assert_eq!(s.interactions()[0].tan, 1f64.to_radians().tan());
}

/// Issue 19, point 2: a bond broken in shear under compression keeps its equilibrium
/// distance and the intact friction angle until its spheres move apart past D_eq, then it is
/// erased and comes back as a contact with the residual friction.
#[test]
fn bond_broken_in_shear_keeps_its_reference_until_it_opens() {
    let mut cfg = table2(Interaction::Range(1.2));
    cfg.cohesion = 1e3; // breaks in shear at once under a small tangential motion
    cfg.residual_friction_deg = Some(20.0);
    let gap = 0.1 * R;
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + gap, 0.0, 0.0)],
        vec![R, R],
    );
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, saxum_core::effect::NONE, 1).unwrap();
    let kn = s.law().kn(R, R);
    let d_eq = s.interactions()[0].d_eq;
    let mut b = Boundary::default();
    let (_, k1) = slots(&s);
    let un = 1e-4 * R;
    s.particles_mut().pos[k1] = Vec3::new(d_eq - un, 0.0, 0.0);
    s.particles_mut().vel[k1] = Vec3::new(0.0, 1.0, 0.0);
    s.compute_forces(1e-6, &mut b);
    assert_eq!(s.cracks().len(), 1);
    assert_eq!(s.cracks()[0].mode, CrackMode::Shear);
    s.particles_mut().vel[k1] = Vec3::zeros();
    s.compute_forces(1e-6, &mut b);
    // Not touching (gap 0.1R) but still compressed relative to D_eq: kn·u_n, tan φ = tan 1°.
    let want = kn * un;
    assert!(
        (s.normal_force(0) - want).abs() <= 1e-6 * want,
        "{}",
        s.normal_force(0)
    );
    assert_eq!(s.interactions()[0].tan, 1f64.to_radians().tan());
    assert!(s.shear_force(0).norm() <= want * 1f64.to_radians().tan() * (1.0 + 1e-12));
    // Moved apart past D_eq: erased, then (spheres apart) nothing; touching: a new contact
    // with tan 20°.
    s.particles_mut().pos[k1] = Vec3::new(d_eq + 1e-6 * R, 0.0, 0.0);
    s.compute_forces(1e-6, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
    s.particles_mut().pos[k1] = Vec3::new(2.0 * R - 1e-6 * R, 0.0, 0.0);
    s.compute_forces(1e-6, &mut b);
    assert_eq!(s.normal_force(0), 0.0);
    let it = s.interactions()[0];
    assert_eq!(it.d_eq, 2.0 * R - 1e-6 * R);
    assert_eq!(it.tan, 20f64.to_radians().tan());
}

/// Issue 19, point 3: a non-touching bonded pair (D = 1.2·2R) sheared at a known relative
/// velocity gets Yade's force increment k_s·α·v·dt with α = (R_a + R_b)/D by default, and
/// k_s·v·dt with the contact-point increment; with spins, Yade's branches are the radii.
#[test]
fn shear_increment_of_a_gapped_bond_is_yades() {
    for (shear, rot) in [
        (ShearIncrement::AvoidRatcheting, false),
        (ShearIncrement::ContactPoint, false),
        (ShearIncrement::AvoidRatcheting, true),
        (ShearIncrement::ContactPoint, true),
    ] {
        let mut cfg = table2(Interaction::Range(1.3));
        cfg.shear_increment = shear;
        let d = 2.4 * R;
        let sp = specimen(vec![Vec3::zeros(), Vec3::new(d, 0.0, 0.0)], vec![R, R]);
        let eff = if rot { vec![ef(Rotation)] } else { vec![] };
        let mut s = DemSolver::new(&sp, 3000.0, &cfg, &eff, 1).unwrap();
        let ks = 0.5 * s.law().kn(R, R);
        let (k0, k1) = slots(&s);
        let (v, w, dt) = (0.2, 30.0, 1e-7);
        s.particles_mut().vel[k1] = Vec3::new(0.0, v, 0.0);
        if rot {
            s.particles_mut().angvel[k0] = Vec3::new(0.0, 0.0, w);
        }
        s.compute_forces(dt, &mut Boundary::default());
        // Relative tangential velocity of b with respect to a along +y.
        let (alpha, arm) = match shear {
            ShearIncrement::AvoidRatcheting => (2.0 * R / d, R),
            ShearIncrement::ContactPoint => (1.0, 0.5 * d),
        };
        let spin = if rot { -w * arm } else { 0.0 };
        let want = ks * (alpha * v + spin) * dt;
        let fs = s.shear_force(0);
        assert!(
            (fs.y - want).abs() <= 1e-12 * want.abs(),
            "{shear:?} rot {rot}: {} vs {want}",
            fs.y
        );
        assert!(fs.x.abs() + fs.z.abs() <= 1e-12 * want.abs());
    }
}

/// Issue 19, point 6: zero strengths. With t = 0 a bond never breaks in tension (Yade tests
/// FnMax > 0); with c = 0 it breaks in shear only once its shear force exceeds the friction
/// F_n·tan φ, not on the first step at rest.
#[test]
fn zero_strengths_are_no_limits_not_zero_limits() {
    let mut cfg = table2(Interaction::Range(1.01));
    cfg.tensile_strength = 0.0;
    cfg.cohesion = 0.0;
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
    );
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, saxum_core::effect::NONE, 1).unwrap();
    let mut b = Boundary::default();
    for _ in 0..3 {
        s.compute_forces(1e-9, &mut b);
    }
    assert!(s.cracks().is_empty(), "a bond at rest broke");
    assert_eq!(s.bonds_intact(), 1);
    // Compressed, sheared below the friction: holds.
    let kn = s.law().kn(R, R);
    let d_eq = s.interactions()[0].d_eq;
    let (_, k1) = slots(&s);
    let un = 1e-4 * R;
    s.particles_mut().pos[k1] = Vec3::new(d_eq - un, 0.0, 0.0);
    let fric = kn * un * 1f64.to_radians().tan();
    let ks = 0.5 * kn;
    let dt = 1e-9;
    s.particles_mut().vel[k1] = Vec3::new(0.0, 0.5 * fric / (ks * dt), 0.0);
    s.compute_forces(dt, &mut b);
    assert!(s.cracks().is_empty());
    // Then past it: breaks in shear.
    s.particles_mut().vel[k1] = Vec3::new(0.0, fric / (ks * dt), 0.0);
    s.compute_forces(dt, &mut b);
    assert_eq!(s.cracks().len(), 1);
    assert_eq!(s.cracks()[0].mode, CrackMode::Shear);
    // Under tension with t = 0 and c = 0 the Mohr–Coulomb limit is negative: a bond pulled
    // apart breaks in shear (Yade), never in tension.
    let sp = specimen(
        vec![Vec3::zeros(), Vec3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
    );
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, saxum_core::effect::NONE, 1).unwrap();
    let (_, k1) = slots(&s);
    s.particles_mut().pos[k1] = Vec3::new(2.0 * R * (1.0 + 1e-3), 0.0, 0.0);
    s.compute_forces(dt, &mut b);
    assert_eq!(s.cracks().len(), 1);
    assert_eq!(s.cracks()[0].mode, CrackMode::Shear);
}

/// Issue 19, point 4: a sphere pressed into a rigid platen by δ carries Y·R·δ, Yade's
/// box and wall contact stiffness (eq. 3 with both geometry radii R).
#[test]
fn platen_contact_stiffness_is_young_times_radius() {
    let sp = specimen(vec![Vec3::new(0.0, R, 0.0)], vec![R]);
    let mut s = DemSolver::new(
        &sp,
        3000.0,
        &table2(Interaction::Range(1.0)),
        saxum_core::effect::NONE,
        1,
    )
    .unwrap();
    let delta = 1e-4 * R;
    let mut b = Boundary {
        walls: vec![saxum_core::boundary::Wall::new(
            1,
            saxum_core::boundary::Side::Low,
            delta,
        )],
        grips: vec![],
    };
    s.compute_forces(1e-9, &mut b);
    let want = 16e9 * R * delta;
    let f = s.particles().force[0];
    assert!((f.y - want).abs() <= 1e-9 * want, "{} vs {want}", f.y);
    assert!((b.walls[0].force.y + want).abs() <= 1e-9 * want);
    assert!((b.walls[0].stiffness - 16e9 * R).abs() <= 1e-6);
}
