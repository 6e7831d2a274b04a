//! Run-time guards (saxum_core::guard) through the command line and the run driver: blow-ups
//! stop as `Diverged` with the step, particle and quantity named, keep the last good state on
//! disk, and exit non-zero.

use saxum::run::{check_guard, prepare, run_scene, RunOptions, StopReason};
use saxum::scene;
use saxum_core::record::{read_cracks, read_curve};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-guard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small_dem() -> PathBuf {
    root().join("tests/scenes/good/small-dem.ron")
}

/// A small GPD uniaxial test with Mohr–Coulomb damage (1,000 particles).
const SMALL_GPD: &str = r#"Scene(
    name: "small-gpd",
    seed: 1,
    specimen: Lattice(shape: Box(size: (0.05, 0.1, 0.05)), kind: SimpleCubic, spacing: 0.005),
    material: (density: 2700.0),
    method: Gpd((young: 30e9, poisson: 0.25,
        criterion: Some(MohrCoulomb(cohesion: 30e6, friction_deg: 30.0, tensile_strength: 5e6)))),
    loading: Uniaxial(axis: Y, rate: Velocity(0.5)),
    effects: [ArtificialViscosity(alpha: 1.0, beta: 1.0)],
    stop: (max_strain: 0.02, post_peak_fraction: 0.5, max_steps: 20000),
    output: (curve_every: 50, plots: false),
)"#;

fn run_cli(scene: &Path, out: &Path, sets: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_saxum"));
    c.arg("run").arg(scene).arg("--out").arg(out);
    for s in sets {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

/// Checks a guard stop: non-zero exit naming the step, summary.json with the guard's record,
/// curve.csv finite up to the last good row, and (snapshots on) a last VTU frame.
fn assert_diverged(out: &Output, dir: &Path, quantity: &str) -> serde_json::Value {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "exit 0 for a blow-up: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("diverged: step "), "{err}");
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json written");
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s["stop"], "Diverged", "{text}");
    assert_eq!(s["guard"]["quantity"], quantity, "{text}");
    assert!(s["guard"]["step"].as_u64().unwrap() > 0);
    let rows = read_curve(&std::fs::read_to_string(dir.join("curve.csv")).unwrap()).unwrap();
    assert!(!rows.is_empty());
    for r in &rows {
        assert!(
            r.sig.iter().chain(&r.eps).all(|x| x.is_finite())
                && r.kinetic.is_finite()
                && r.strain_energy.is_finite(),
            "non-finite row at step {}",
            r.step
        );
        assert!(r.step < s["guard"]["step"].as_u64().unwrap());
    }
    // cracks.csv and the summary's counts stop at the last state that passed the guard.
    if let Ok(text) = std::fs::read_to_string(dir.join("cracks.csv")) {
        let cracks = read_cracks(&text).unwrap();
        // The last state that passed: the last curve row or the last frame.
        let frame = std::fs::read_to_string(dir.join("vtu/particles.pvd"))
            .ok()
            .and_then(|pvd| {
                pvd.lines()
                    .filter_map(|l| {
                        l.split("particles_")
                            .nth(1)?
                            .split('.')
                            .next()?
                            .parse()
                            .ok()
                    })
                    .max()
            })
            .unwrap_or(0u64);
        let last_good = rows.last().unwrap().step.max(frame);
        assert!(cracks.iter().all(|c| c.step <= last_good));
        let counted: u64 = ["tensile", "shear"]
            .iter()
            .map(|m| s["cracks"][m].as_u64().unwrap())
            .sum();
        assert_eq!(counted, cracks.len() as u64, "{text}");
    }
    s
}

/// Issue 22 point 2: `ViscousDamping(ratio: 100)` on the DEM scene (c·dt ≫ 2: the damping
/// term itself is unstable) used to stop as `MaxStrain` at ε = −0.16 with 1 GPa and 2e8 J of
/// kinetic energy and exit 0.
#[test]
fn dem_with_viscous_damping_100_stops_diverged_with_last_good_frame() {
    let dir = tmp("dem-visc");
    let out = run_cli(
        &small_dem(),
        &dir,
        &[
            "effects=[Rotation, ViscousDamping(ratio: 100.0)]",
            "output.plots=false",
            "output.snapshot_every=5",
        ],
    );
    let s = assert_diverged(&out, &dir, "kinetic energy");
    assert!(s["guard"]["value"].as_f64().unwrap() > s["guard"]["limit"].as_f64().unwrap());
    let msg = s["guard"]["message"].as_str().unwrap();
    assert!(msg.contains("exceeds 100 ×"), "{msg}");
    // The last frame is the last state that passed the check: finite velocities.
    let pvd = std::fs::read_to_string(dir.join("vtu/particles.pvd")).unwrap();
    let last = pvd
        .lines()
        .rev()
        .find_map(|l| l.split("file=\"").nth(1))
        .unwrap()
        .trim_end_matches("\"/>")
        .to_string();
    let vtu = std::fs::read_to_string(dir.join("vtu").join(&last)).unwrap();
    assert!(
        !vtu.contains("NaN") && !vtu.contains("inf"),
        "{last} holds non-finite values"
    );
}

/// Issue 22 point 2: a GPD scene with `ViscousDamping(ratio: 1e9)` used to stop as
/// `PostPeakDrop` with a 2e17 Pa peak and exit 0.
#[test]
fn gpd_with_viscous_damping_1e9_stops_diverged() {
    let dir = tmp("gpd-visc");
    let scene = dir.join("gpd.ron");
    std::fs::write(&scene, SMALL_GPD).unwrap();
    let out = run_cli(
        &scene,
        &dir.join("run"),
        &["effects=[ArtificialViscosity(alpha: 1.0, beta: 1.0), ViscousDamping(ratio: 1e9)]"],
    );
    let s = assert_diverged(&out, &dir.join("run"), "distance outside the specimen");
    assert!(s["guard"]["particle"].is_u64(), "{s}");
    // The peak reported is that of the good rows, not 1e15 Pa.
    assert!(s["peak_stress"].as_f64().unwrap() < 1e9, "{s}");
}

/// A NaN in one particle's velocity (as two coincident spheres give: their bond has no
/// normal) is caught by the driver's guard, which names the particle by its original id.
#[test]
fn the_driver_guard_names_the_original_id_of_a_nan_particle() {
    let loaded = scene::load_with(&small_dem(), &[]).unwrap();
    let mut sim = prepare(&loaded).unwrap();
    assert_eq!(check_guard(&sim), None);
    let slot = sim.solver.particles().slot_of(57);
    assert_ne!(
        slot, 57,
        "the particles are spatially sorted: slot and id differ"
    );
    sim.solver.particles_mut().vel[slot].x = f64::NAN;
    let t = check_guard(&sim).expect("a NaN velocity trips the guard");
    assert_eq!(t.particle, Some(57));
    assert_eq!(t.message, "step 0: particle 57 velocity is NaN");
}

/// Issue 22 point 1: two coincident imported spheres under `Free` loading with snapshots on
/// used to run to max_steps with NaN in curve.csv and then panic in the strain-field code,
/// writing no summary.json. The import may refuse the file, or the run stops as `Diverged`;
/// either way: no panic, a non-zero exit, and for a run its summary.
#[test]
fn coincident_spheres_under_free_loading_never_panic_nor_exit_zero() {
    let dir = tmp("coincident");
    let packing = dir.join("dup.xyzr");
    let out = Command::new(env!("CARGO_BIN_EXE_saxum"))
        .arg("export")
        .arg(small_dem())
        .arg(&packing)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&packing).unwrap();
    let repeated = text.lines().nth(3).unwrap().to_string();
    std::fs::write(&packing, format!("{text}{repeated}\n")).unwrap();
    let scene = std::fs::read_to_string(small_dem())
        .unwrap()
        .replace(
            "Packing(shape: Box(size: (0.1, 0.2, 0.1)), count: 500, radius_ratio: 2.0)",
            "Import(path: \"dup.xyzr\")",
        )
        .replace(
            "loading: Uniaxial(axis: Y, rate: Velocity(0.025))",
            "loading: Free",
        );
    let scene_path = dir.join("dup.ron");
    std::fs::write(&scene_path, scene).unwrap();
    let run = dir.join("run");
    let out = run_cli(
        &scene_path,
        &run,
        &[
            "stop.max_steps=500",
            "output.plots=false",
            "output.snapshot_every=100",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "exit 0: {err}");
    assert!(!err.contains("panicked"), "{err}");
    if run.join("summary.json").exists() {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["stop"], "Diverged", "{s}");
        assert!(s["guard"]["particle"].is_u64(), "{s}");
    } else {
        assert!(
            err.contains("dup.xyzr"),
            "refused without naming the file: {err}"
        );
    }
}

/// A normal run passes every check (the guard does not trip on real results).
#[test]
fn a_normal_run_is_not_stopped_by_the_guard() {
    let sets = vec![
        "output.plots=false".to_string(),
        "stop.max_strain=0.002".to_string(),
    ];
    let loaded = scene::load_with(&small_dem(), &sets).unwrap();
    let dir = tmp("normal");
    let r = run_scene(
        &loaded,
        &RunOptions {
            out: Some(dir),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.summary.stop, StopReason::MaxStrain);
    assert!(r.summary.guard.is_none());
}
