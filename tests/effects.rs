//! Effects under both methods. A body effect written once (`BodyForce`, `Gravity`) runs under
//! the bonded DEM and GPD with the same physics: on a free specimen a uniform force per unit
//! volume b accelerates every particle by a = b/ρ. The step starts from the forces of the
//! previous step (zero before the first one), so after N kick–drift–kick steps of dt the total
//! momentum is b·V·(N − ½)·dt and the centre of mass has moved a·dt²·N(N − 1)/2, exactly. A
//! method's own effect is rejected under the other method, naming the effect and the method.

use saxum::scene;
use saxum_core::specimen;
use saxum_core::{Boundary, Vec3};
use std::path::Path;

const DEM: &str = r#"Scene(
    name: "body-force-dem",
    seed: 3,
    specimen: Packing(shape: Box(size: (0.05, 0.05, 0.05)), count: 300, radius_ratio: 2.0),
    material: (density: 2500.0),
    method: Dem((young: 10e9, stiffness_ratio: 0.5, tensile_strength: 1e9, cohesion: 1e10,
                 friction_deg: 30.0, interaction: Range(1.2))),
    loading: Uniaxial(axis: Y, rate: Velocity(0.01)),
    effects: EFFECTS,
    stop: (max_steps: 10),
)"#;

const GPD: &str = r#"Scene(
    name: "body-force-gpd",
    seed: 3,
    specimen: Lattice(shape: Box(size: (0.05, 0.05, 0.05)), kind: SimpleCubic, spacing: 0.01),
    material: (density: 2500.0),
    method: Gpd((young: 10e9, poisson: 0.25)),
    loading: Uniaxial(axis: Y, rate: Velocity(0.01)),
    effects: EFFECTS,
    stop: (max_steps: 10),
)"#;

fn parse(template: &str, effects: &str) -> Result<scene::Scene, scene::SceneError> {
    scene::parse(&template.replace("EFFECTS", effects), "test.ron")
}

/// Runs `steps` steps of the scene's solver on a free specimen (no walls or grips); returns
/// (total momentum, centre-of-mass displacement, total solid volume, dt).
fn free_run(s: &scene::Scene, steps: usize) -> (Vec3, Vec3, f64, f64) {
    let sp = specimen::generate(&s.specimen, s.seed, Path::new(".")).unwrap();
    let mut solver = saxum::build_solver(s, &sp).unwrap();
    let mut b = Boundary::default();
    let com = |p: &saxum_core::ParticleSet| {
        let m: f64 = p.mass.iter().sum();
        p.pos
            .iter()
            .zip(&p.mass)
            .fold(Vec3::zeros(), |a, (x, mi)| a + x * *mi)
            / m
    };
    let c0 = com(solver.particles());
    let dt = solver.stable_dt();
    for _ in 0..steps {
        solver.step(dt, &mut b);
    }
    let p = solver.particles();
    let vol: f64 = p.mass.iter().sum::<f64>() / s.material.density;
    assert!((solver.time() - dt * steps as f64).abs() <= 1e-12 * solver.time());
    (p.momentum(), com(p) - c0, vol, dt)
}

#[test]
fn body_force_runs_under_both_methods_with_the_same_physics() {
    let b = Vec3::new(0.0, -3.0e4, 1.0e4);
    let list = "[BodyForce(b: (0.0, -3.0e4, 1.0e4))]";
    for template in [DEM, GPD] {
        let s = parse(template, list).unwrap();
        let n = 200.0;
        let (p, dx, vol, dt) = free_run(&s, n as usize);
        let want_p = b * vol * ((n - 0.5) * dt);
        assert!(
            (p - want_p).norm() <= 1e-9 * want_p.norm(),
            "{}: momentum {p:?}, want {want_p:?}",
            s.name
        );
        let want_x = b / s.material.density * (dt * dt * n * (n - 1.0) / 2.0);
        assert!(
            (dx - want_x).norm() <= 1e-6 * want_x.norm(),
            "{}: centre of mass moved {dx:?}, want {want_x:?}",
            s.name
        );
    }
}

#[test]
fn body_force_and_gravity_add_up_and_are_listed_with_their_stage() {
    for template in [DEM, GPD] {
        let s = parse(
            template,
            "[Gravity(g: (0.0, -9.81, 0.0)), BodyForce(b: (0.0, -2.0e4, 0.0))]",
        )
        .unwrap();
        let (p, _, vol, dt) = free_run(&s, 50);
        let mass = vol * s.material.density;
        let want = (-9.81 * mass - 2.0e4 * vol) * (49.5 * dt);
        assert!((p.y - want).abs() <= 1e-9 * want.abs(), "{}: {p:?}", s.name);
        let sp = specimen::generate(&s.specimen, s.seed, Path::new(".")).unwrap();
        let solver = saxum::build_solver(&s, &sp).unwrap();
        let fx: Vec<String> = solver
            .active_effects()
            .iter()
            .map(|e| format!("{}: {}", e.name, e.placement))
            .collect();
        assert_eq!(
            fx,
            ["Gravity: stage Force", "BodyForce: stage Force"],
            "{}",
            s.name
        );
    }
}

#[test]
fn method_effects_are_rejected_under_the_other_method() {
    let e = parse(GPD, "[Rotation]").unwrap_err().to_string();
    assert!(
        e.contains("effects[0]") && e.contains("Rotation does not apply to the gpd method"),
        "{e}"
    );
    let e = parse(DEM, "[ArtificialViscosity(alpha: 1.0, beta: 1.0)]")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ArtificialViscosity does not apply to the dem method"),
        "{e}"
    );
    let e = parse(
        DEM,
        "[BodyForce(b: (0.0, 1.0, 0.0)), BodyForce(b: (1.0, 0.0, 0.0))]",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("listed twice"), "{e}");
    let e = parse(DEM, "[BodyForce(b: (0.0, 1.0))]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("test.ron:") && e.contains("effects"), "{e}");
}

#[test]
fn effect_entries_round_trip_through_the_resolved_scene() {
    let s = parse(
        DEM,
        "[Rotation, LocalDamping(lambda: 0.3, form: MidStep), BodyForce(b: (1.0, 2.0, 3.0)), Gravity(g: (0.0, 0.0, -9.81))]",
    )
    .unwrap();
    let back = scene::parse(&s.to_ron(), "resolved").unwrap();
    assert_eq!(back, s);
}
