//! Free bonded clusters: energy and momentum conservation without damping, and bit-for-bit
//! independence of the result from the number of rayon threads.

mod common;
use common::*;
use saxum_core::effect::{entry as ef, Entry};
use saxum_core::{Boundary, Solver, Vec3};
use saxum_dem::config::{Interaction, ShearIncrement};
use saxum_dem::effects::{LocalDamping, Rotation};
use saxum_dem::DemSolver;

fn cluster(n: usize, strong: bool, effects: &[Entry], vmax: f64, safety: f64) -> DemSolver {
    cluster_with(
        n,
        strong,
        effects,
        vmax,
        safety,
        ShearIncrement::AvoidRatcheting,
    )
}

fn cluster_with(
    n: usize,
    strong: bool,
    effects: &[Entry],
    vmax: f64,
    safety: f64,
    shear: ShearIncrement,
) -> DemSolver {
    let sp = jittered_lattice(n, n, n, 0.02, 0.08);
    let mut cfg = table2(Interaction::Coordination(8.0));
    cfg.timestep_safety = safety;
    cfg.shear_increment = shear;
    if strong {
        cfg.tensile_strength = 1e13;
        cfg.cohesion = 1e13;
    }
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, effects, 7).unwrap();
    let p = s.particles_mut();
    let mut mom = Vec3::zeros();
    let mut mass = 0.0;
    for i in 0..p.len() {
        let id = p.id[i] as usize;
        p.vel[i] = Vec3::new(u(5, id, 0) - 0.5, u(5, id, 1) - 0.5, u(5, id, 2) - 0.5) * vmax;
        mom += p.vel[i] * p.mass[i];
        mass += p.mass[i];
    }
    for i in 0..p.len() {
        p.vel[i] -= mom / mass;
    }
    if p.has_rotation() {
        for i in 0..p.len() {
            let id = p.id[i] as usize;
            p.angvel[i] =
                Vec3::new(u(6, id, 0) - 0.5, u(6, id, 1) - 0.5, u(6, id, 2) - 0.5) * (vmax / 0.01);
        }
    }
    s
}

/// The bonds are created at their current length as the kernel measures it, so a specimen at
/// rest carries no force at all, exactly (seed 001: stress-free initial state, D_eq = D).
#[test]
fn initial_state_is_stress_free_exactly() {
    for effects in [vec![], vec![ef(Rotation)]] {
        let mut s = cluster(6, false, &effects, 0.0, 0.5);
        let mut b = Boundary::default();
        let dt = s.stable_dt();
        s.compute_forces(dt, &mut b);
        let p = s.particles();
        assert!(s.bonds_initial() > 500);
        for i in 0..p.len() {
            assert_eq!(p.force[i], Vec3::zeros(), "particle {i}");
            if p.has_rotation() {
                assert_eq!(p.torque[i], Vec3::zeros(), "particle {i}");
            }
        }
        assert_eq!(s.energies().strain, 0.0);
    }
}

/// Undamped, unbreakable cluster with random velocities. Kick–drift–kick conserves a shadow
/// energy: the sampled energy oscillates by O((ω·dt)²) (≈ 3% at the production step s = 0.5,
/// where the stiffest particle has ω·dt ≈ 0.5) but does not drift. Two checks: at s = 0.5 the
/// drift of the energy averaged over the first and the last 2,000 of 10⁴ steps; at s = 0.02
/// the largest relative error over all 10⁴ steps. Both ≤ 1e-4, with and without rotation.
/// With the contact-point shear increment, whose shear spring is the potential of the forces
/// it applies; Yade's default increment scales the relative translation by
/// α = (R_a + R_b)/D but not the forces, so it is not conservative for bonds with
/// D ≠ R_a + R_b (see `avoid_ratcheting_is_not_conservative_for_gapped_bonds`).
#[test]
fn energy_conserved_without_damping() {
    for effects in [vec![], vec![ef(Rotation)]] {
        for safety in [0.5, 0.02] {
            let mut s = cluster_with(
                5,
                true,
                &effects,
                0.05,
                safety,
                ShearIncrement::ContactPoint,
            );
            let dt = s.stable_dt();
            let mut b = Boundary::default();
            let e0 = s.energies();
            let total0 = e0.kinetic + e0.strain;
            let (mut worst, mut first, mut last) = (0.0f64, 0.0, 0.0);
            for k in 0..10_000 {
                s.step(dt, &mut b);
                let e = s.energies();
                let d = ((e.kinetic + e.strain) - total0) / total0;
                worst = worst.max(d.abs());
                if k < 2000 {
                    first += d / 2000.0;
                } else if k >= 8000 {
                    last += d / 2000.0;
                }
            }
            let e = s.energies();
            let drift = (last - first).abs();
            println!(
                "rotation {} s {safety}: strain/E0 {:.3}, windowed drift {drift:.3e}, worst {worst:.3e}",
                !effects.is_empty(),
                e.strain / total0
            );
            assert!(e.strain > 0.01 * total0, "the bonds must have been loaded");
            assert!(drift <= 1e-4, "relative energy drift {drift}");
            if safety < 0.1 {
                assert!(worst <= 1e-4, "relative energy error {worst}");
            }
            assert_eq!(e.damped, 0.0);
            assert!(s.cracks().is_empty());
        }
    }
}

/// Yade's default shear increment (α = (R_a + R_b)/D on the relative translation, forces
/// unscaled) does work that the shear springs do not store when bonds are longer than
/// touching: the same undamped cluster as `energy_conserved_without_damping` drifts by
/// well over its 1e-4 bound, which the contact-point increment holds. This documents the
/// price of the default (it is Yade's).
#[test]
fn avoid_ratcheting_is_not_conservative_for_gapped_bonds() {
    let mut s = cluster(5, true, saxum_core::effect::NONE, 0.05, 0.5);
    let dt = s.stable_dt();
    let mut b = Boundary::default();
    let e0 = s.energies();
    let total0 = e0.kinetic + e0.strain;
    let (mut first, mut last) = (0.0, 0.0);
    for k in 0..10_000 {
        s.step(dt, &mut b);
        let e = s.energies();
        let d = ((e.kinetic + e.strain) - total0) / total0;
        if k < 2000 {
            first += d / 2000.0;
        } else if k >= 8000 {
            last += d / 2000.0;
        }
    }
    let drift: f64 = last - first;
    println!("avoid-ratcheting windowed drift {drift:.3e}");
    assert!(drift.abs() > 1e-4, "drift {drift}");
}

#[test]
fn momentum_conserved_in_free_cluster() {
    let mut s = cluster(5, true, &[ef(Rotation)], 0.05, 0.5);
    let dt = s.stable_dt();
    let mut b = Boundary::default();
    let p = s.particles();
    let scale_p: f64 = p.mass.iter().zip(&p.vel).map(|(m, v)| m * v.norm()).sum();
    let p0 = p.momentum();
    let l0 = p.angular_momentum();
    let scale_l: f64 = (0..p.len())
        .map(|i| p.mass[i] * p.pos[i].norm() * p.vel[i].norm() + p.inertia[i] * p.angvel[i].norm())
        .sum();
    for _ in 0..2000 {
        s.step(dt, &mut b);
    }
    let p = s.particles();
    let dp = (p.momentum() - p0).norm() / scale_p;
    let dl = (p.angular_momentum() - l0).norm() / scale_l;
    println!("momentum drift {dp:.3e}, angular momentum drift {dl:.3e}");
    assert!(dp < 1e-12, "linear momentum drift {dp}");
    assert!(dl < 1e-8, "angular momentum drift {dl}");
}

type RunResult = (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, usize, f64);

fn run_with_threads(threads: usize) -> RunResult {
    run_with(threads, Boundary::default())
}

/// The breaking, damped, spinning cluster for 300 steps on `threads` threads with boundary
/// `b`.
fn run_with(threads: usize, mut b: Boundary) -> RunResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = cluster(
            11,
            false,
            &[
                ef(Rotation),
                ef(LocalDamping {
                    lambda: 0.4,
                    form: Default::default(),
                }),
            ],
            3.0,
            0.5,
        );
        let dt = s.stable_dt();
        for _ in 0..300 {
            s.step(dt, &mut b);
        }
        let p = s.particles();
        (
            p.pos.clone(),
            p.vel.clone(),
            p.angvel.clone(),
            s.cracks().len(),
            s.energies().damped,
        )
    })
}

/// Both runs broke bonds and agree bit for bit (positions, velocities, spins, crack count,
/// damped energy).
fn assert_identical(r1: &RunResult, r2: &RunResult, what: &str) {
    assert!(r1.3 > 0, "the test should break some bonds");
    assert_eq!(r1.3, r2.3, "{what}: crack counts differ");
    assert!(
        r1.0 == r2.0 && r1.1 == r2.1 && r1.2 == r2.2,
        "{what}: results differ"
    );
    assert_eq!(
        r1.4.to_bits(),
        r2.4.to_bits(),
        "{what}: damped energy differs"
    );
}

#[test]
fn identical_with_one_and_two_threads() {
    let r1 = run_with_threads(1);
    let r2 = run_with_threads(2);
    println!("cracks in the thread test: {}", r1.3);
    assert_identical(&r1, &r2, "1 vs 2 threads");
}

/// Without grips the kick, drift and kernel records run as one fused pass; with a grip (here
/// one whose flag no particle carries, so it changes nothing) as separate passes. Both must
/// give the same trajectory bit for bit.
#[test]
fn fused_and_separate_integration_passes_agree() {
    let fused = run_with(1, Boundary::default());
    let b = Boundary {
        grips: vec![saxum_core::Grip {
            flag: saxum_core::particles::flags::GRIP_HIGH,
            vel: Vec3::zeros(),
            force: Vec3::zeros(),
            displacement: Vec3::zeros(),
        }],
        ..Boundary::default()
    };
    let separate = run_with(1, b);
    assert_identical(&fused, &separate, "fused vs separate passes");
}

/// A force evaluation called directly after a step reads the velocities and spins of the end
/// of that step (the kernel's packed records are refreshed, not read stale): the same forces
/// as on a solver whose particles were just handed out for editing.
#[test]
fn forces_after_a_step_read_the_current_velocities() {
    let effects = [ef(Rotation)];
    let mut s1 = cluster(5, true, &effects, 0.05, 0.5);
    let mut s2 = cluster(5, true, &effects, 0.05, 0.5);
    let dt = s1.stable_dt();
    let mut b = Boundary::default();
    for s in [&mut s1, &mut s2] {
        for _ in 0..20 {
            s.step(dt, &mut b);
        }
    }
    s1.compute_forces(dt, &mut b);
    let _ = s2.particles_mut();
    s2.compute_forces(dt, &mut b);
    let (p1, p2) = (s1.particles(), s2.particles());
    assert!(p1.force.iter().any(|f| *f != Vec3::zeros()));
    assert_eq!(p1.force, p2.force);
    assert_eq!(p1.torque, p2.torque);
}
