//! Loading platens with the real solvers: servo accuracy, platen-measured elastic constants
//! against an independent measurement, and the true-triaxial scene under both methods.

use saxum::run::{advance, prepare, record_row, Simulation};
use saxum::scene;
use saxum_core::record::CurveRow;
use saxum_core::{Mat3, Vec3};
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The small DEM scene with `loading` replaced (RON text) and `--set` overrides.
fn small(loading: Option<&str>, sets: &[&str]) -> Simulation {
    let path = root().join("tests/scenes/good/small-dem.ron");
    let mut text = std::fs::read_to_string(&path).unwrap();
    if let Some(l) = loading {
        text = text.replace("Uniaxial(axis: Y, rate: Velocity(0.025))", l);
    }
    let tmp = std::env::temp_dir().join(format!(
        "saxum-loading-{}-{}.ron",
        std::process::id(),
        sets.len() + loading.map_or(0, str::len)
    ));
    std::fs::write(&tmp, text).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let l = scene::load_with(&tmp, &sets).unwrap();
    let _ = std::fs::remove_file(&tmp);
    prepare(&l).unwrap()
}

fn step(sim: &mut Simulation) {
    let dt = sim.solver.stable_dt();
    advance(sim, dt);
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Conventional triaxial on a small bonded-DEM specimen: the servo reaches σ2 = σ3 = 2 MPa
/// within 1% (consolidation ends only when it has) and holds it within 2% while the axial
/// platens load the specimen.
#[test]
fn dem_triaxial_servo_reaches_and_holds_the_confining_stress() {
    let target = 2e6;
    let mut sim = small(
        Some("Triaxial(axis: Y, rate: Velocity(0.025), confining: 2e6)"),
        &["method.tensile_strength=1e9", "method.cohesion=1e10"],
    );
    let mut guard = 0;
    while sim.controller.phase() == 0 {
        step(&mut sim);
        guard += 1;
        assert!(guard < 200_000, "consolidation never settled");
    }
    let row = record_row(&sim);
    for k in 0..3 {
        assert!(
            rel(row.sig[k], target) < 0.01,
            "σ{} = {} at the end of consolidation",
            k + 1,
            row.sig[k]
        );
    }
    let mut worst: f64 = 0.0;
    let mut last = row;
    while last.eps[0] < 2e-3 {
        for _ in 0..50 {
            step(&mut sim);
        }
        last = record_row(&sim);
        worst = worst
            .max(rel(last.sig[1], target))
            .max(rel(last.sig[2], target));
    }
    assert!(
        last.sig[0] > 5.0 * target,
        "axial loading happened: σ1 = {}",
        last.sig[0]
    );
    assert!(
        worst < 0.02,
        "lateral stress drifted by {:.2}%",
        100.0 * worst
    );
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Volume-averaged particle stress (tension positive) and positions of the current state.
fn particle_state(sim: &Simulation) -> (Mat3, Vec<Vec3>) {
    let s = sim.solver.as_ref();
    let (mut stress, mut vol) = (Vec::new(), Vec::new());
    s.stress(&mut stress);
    s.volumes(&mut vol);
    let vtot: f64 = vol.iter().sum();
    let mean = stress
        .iter()
        .zip(&vol)
        .fold(Mat3::zeros(), |acc, (m, v)| acc + m * *v)
        / vtot;
    (mean, s.particles().pos.clone())
}

/// Elastic loading of an unbreakable bonded specimen in a triaxial cell (lateral servo walls at
/// a small confining stress, so the lateral strains are measured by platens too): E and ν from
/// the platens (wall loads / areas, wall separations) agree within 5% with E and ν from the
/// volume-averaged Love–Weber particle stress against the mean least-squares strain field of
/// the interior particles, both over the axial-loading increment.
#[test]
fn dem_platen_elastic_constants_match_particle_measurement() {
    let mut sim = small(
        Some("Triaxial(axis: Y, rate: Velocity(0.025), confining: 0.5e6)"),
        &[
            "method.tensile_strength=1e12",
            "method.cohesion=1e12",
            "specimen.count=2000",
        ],
    );
    while sim.controller.phase() == 0 {
        step(&mut sim);
    }
    let r0 = record_row(&sim);
    let (s0, x0) = particle_state(&sim);
    let mut rows: Vec<CurveRow> = Vec::new();
    while rows.last().is_none_or(|r| r.eps[0] - r0.eps[0] < 1.5e-3) {
        for _ in 0..50 {
            step(&mut sim);
        }
        rows.push(record_row(&sim));
    }
    // Platens: tangent over the upper half of the increment (past the ramp-up).
    let upper: Vec<&CurveRow> = rows
        .iter()
        .filter(|r| r.eps[0] - r0.eps[0] > 0.5e-3)
        .collect();
    let e1: Vec<f64> = upper.iter().map(|r| r.eps[0]).collect();
    let q: Vec<f64> = upper.iter().map(|r| r.sig[0] - r.sig[2]).collect();
    let lat: Vec<f64> = upper.iter().map(|r| 0.5 * (r.eps[1] + r.eps[2])).collect();
    let e_platen = slope(&e1, &q);
    let nu_platen = -slope(&e1, &lat);

    // Independent: particle stress increment and the interior strain-field increment.
    let (s1, x1) = particle_state(&sim);
    let p = sim.solver.particles();
    let field = saxum_analysis::strain::incremental_strain(
        &x0,
        &x1,
        &saxum_analysis::strain::StrainOptions::for_radii(&p.radius),
    );
    let (lo, hi) = p.bounds();
    let margin = 3.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let (mut eps, mut n) = (Mat3::zeros(), 0.0);
    for i in 0..p.len() {
        let x = x0[i];
        if field.valid[i] && (0..3).all(|k| x[k] - lo[k] > margin && hi[k] - x[k] > margin) {
            eps += field.strain[i];
            n += 1.0;
        }
    }
    eps /= n;
    let ds = -(s1 - s0); // compression positive
    let (de1, de_lat) = (eps[(1, 1)], 0.5 * (eps[(0, 0)] + eps[(2, 2)]));
    // Small lateral stress increment (servo): E = Δσ1/Δε1 with the Δσ3 correction of Hooke's law.
    let nu_particles = -de_lat / de1;
    let dsl = 0.5 * (ds[(0, 0)] + ds[(2, 2)]);
    let e_particles = (ds[(1, 1)] - 2.0 * nu_particles * dsl) / de1;
    println!(
        "E platen {:.3} GPa, particles {:.3} GPa; nu platen {:.4}, particles {:.4}; interior {}",
        e_platen * 1e-9,
        e_particles * 1e-9,
        nu_platen,
        nu_particles,
        n
    );
    assert!(
        rel(e_platen, e_particles) < 0.05,
        "E differs by {:.1}%",
        100.0 * rel(e_platen, e_particles)
    );
    assert!(
        rel(nu_platen, nu_particles) < 0.05,
        "ν differs by {:.1}%",
        100.0 * rel(nu_platen, nu_particles)
    );
}

/// The seed-000 true-triaxial cube runs under DEM and GPD with the same command apart from
/// the scene's method.
#[test]
fn true_triaxial_scene_runs_under_both_methods() {
    for m in ["dem", "gpd"] {
        let dir = std::env::temp_dir().join(format!("saxum-tt-{}-{m}", std::process::id()));
        let out = Command::new(env!("CARGO_BIN_EXE_saxum"))
            .arg("run")
            .arg(root().join(format!("configs/cube-true-triaxial-{m}.ron")))
            .arg("--out")
            .arg(&dir)
            .args(["--set", "stop.max_steps=300", "--set", "output.plots=false"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{m}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
        let curve = saxum_core::record::read_curve(&text).unwrap();
        let last = curve.last().unwrap();
        assert_eq!(last.step, 300);
        assert_eq!(last.axes, [1, 0, 2], "{m}: σ1 on y, σ2 on x, σ3 on z");
        // The servo walls are pressing on the specimen.
        assert!(last.sig.iter().all(|s| *s > 0.0), "{m}: {:?}", last.sig);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The Love–Weber stresses of a bonded specimen between platens add up to the virial of the
/// external forces: with each pair force applied at one contact point shared by both spheres,
/// `Σ_i V_i σ_i = Σ_c x_c ⊗ f_c (wall contacts) − Σ_i x_i ⊗ F_i` (F_i the net force on sphere
/// i, non-zero while it accelerates). Along the loading axis the wall contacts lie on the
/// platens (within the overlap δ/2 ≪ L), so `Σ_i V_i σ_yy,i = Σ_w y_w·F_w − Σ_i y_i F_y,i`
/// with `F_w` the force of the specimen on the wall's contacts. Checked in the middle of the
/// elastic loading, undamped so that the net forces are the contact forces.
#[test]
fn dem_particle_stresses_balance_the_platen_loads() {
    let mut sim = small(
        None,
        &[
            "method.tensile_strength=1e12",
            "method.cohesion=1e12",
            "effects=[Rotation]",
        ],
    );
    for _ in 0..6000 {
        step(&mut sim);
    }
    let s = sim.solver.as_ref();
    let (mut stress, mut vol) = (Vec::new(), Vec::new());
    s.stress(&mut stress);
    s.volumes(&mut vol);
    // σ_i is the Love–Weber sum over the solver's particle volume V_i.
    let p = s.particles();
    let lhs: f64 = stress.iter().zip(&vol).map(|(m, v)| m[(1, 1)] * v).sum();
    let walls: f64 = sim
        .boundary
        .walls
        .iter()
        .filter(|w| w.axis == 1 && w.active)
        .map(|w| w.pos * -w.force[1])
        .sum();
    let inertia: f64 = p.pos.iter().zip(&p.force).map(|(x, f)| x.y * f.y).sum();
    let rhs = walls - inertia;
    let load = sim
        .boundary
        .walls
        .iter()
        .filter(|w| w.axis == 1)
        .map(|w| w.force[1].abs())
        .fold(0.0, f64::max);
    println!(
        "Σ V σ_yy = {lhs:.6e}, virial {rhs:.6e} (walls {walls:.6e}), platen load {load:.3e} N"
    );
    assert!(load > 1e3, "the platens load the specimen: {load} N");
    assert!(
        rel(lhs, rhs) < 2e-3,
        "Σ V σ_yy = {lhs:e} against the virial {rhs:e}"
    );
}
