//! Stability suite (reduced sizes) and the energy balance of `curve.csv`: each hard case ends
//! with a clear status, no NaN, and bounded energy (kinetic + strain ≤ work supplied).

use saxum::run::{run_scene, RunOptions, RunResult, StopReason};
use saxum::scene;
use saxum_core::record::CurveRow;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(name: &str, sets: &[&str]) -> RunResult {
    let mut v: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    v.push("output.plots=false".into());
    v.push("output.cracks=false".into());
    let loaded = scene::load_with(&root().join("tests/scenes/good/small-dem.ron"), &v).unwrap();
    let dir = std::env::temp_dir().join(format!("saxum-stab-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run_scene(
        &loaded,
        &RunOptions {
            out: Some(dir),
            ..Default::default()
        },
    )
    .unwrap()
}

/// No NaN, a stop that is not a failure, and energy bounded by the work supplied: the stored
/// energy never exceeds 1.05 × the work of the platens (+ 1 mJ).
fn assert_stable(r: &RunResult, what: &str) {
    assert!(
        !matches!(
            r.summary.stop,
            StopReason::Diverged | StopReason::Unstable | StopReason::StageNotReached
        ),
        "{what}: stopped as {:?}: {:?}",
        r.summary.stop,
        r.summary.guard
    );
    for row in &r.curve {
        let energies = [
            row.kinetic,
            row.strain_energy,
            row.work,
            row.dissipated,
            row.energy_error,
        ];
        let mut all = row.sig.iter().chain(&row.eps).chain(&energies);
        assert!(all.all(|x| x.is_finite()), "{what}: non-finite row {}", row.step);
        let stored = row.kinetic + row.strain_energy;
        assert!(
            stored <= 1.05 * (row.work + row.body_work).abs() + 1e-3,
            "{what}: step {}: stored {stored:.4e} J > work {:.4e} J",
            row.step,
            row.work
        );
    }
}

/// Largest |energy_error| / work over the rows after the first tenth of the run.
fn worst_balance(rows: &[CurveRow]) -> f64 {
    let n = rows.len();
    rows[n / 10..]
        .iter()
        .filter(|r| r.work > 0.0)
        .map(|r| (r.energy_error / r.work).abs())
        .fold(0.0, f64::max)
}

/// The tolerance of the energy balance (docs/validation.md): |W − (ΔK + ΔU + D)| ≤ 1 % of W
/// for the DEM with the energy-conserving shear increment (measured: 5e-6 elastic, 0.2 %
/// cracking on this specimen).
const BALANCE_TOL: f64 = 0.01;

#[test]
fn dem_energy_balance_elastic_run() {
    // Unbreakable bonds; a fast platen and viscous damping on top of the local damping so
    // that damping takes a share of the work larger than the tolerance.
    let r = run(
        "balance-elastic",
        &[
            "method.shear_increment=ContactPoint",
            "method.tensile_strength=1e12",
            "method.cohesion=1e12",
            "loading.rate=Velocity(0.5)",
            "effects=[Rotation, LocalDamping(lambda: 0.4), ViscousDamping(ratio: 0.05)]",
            "stop.max_strain=0.002",
            "output.curve_every=20",
        ],
    );
    assert_stable(&r, "elastic");
    let last = r.curve.last().unwrap();
    assert_eq!(last.fracture, 0.0);
    let worst = worst_balance(&r.curve);
    assert!(worst < BALANCE_TOL, "balance error {worst:.3e} of W");
    // The test sees a dropped term: damping is a larger share than the tolerance.
    assert!(last.damped > BALANCE_TOL * last.work, "{last:?}");
}

#[test]
fn dem_energy_balance_cracking_run() {
    let r = run(
        "balance-cracking",
        &["method.shear_increment=ContactPoint", "stop.max_strain=0.006"],
    );
    assert_stable(&r, "cracking");
    let last = r.curve.last().unwrap();
    assert!(last.cracks_tensile + last.cracks_shear > 50, "{last:?}");
    let worst = worst_balance(&r.curve);
    assert!(worst < BALANCE_TOL, "balance error {worst:.3e} of W");
    // Dropping the fracture or the damping term breaks the balance.
    assert!(last.fracture > BALANCE_TOL * last.work, "{last:?}");
    assert!(last.damped > BALANCE_TOL * last.work, "{last:?}");
}

/// Rmax/Rmin = 5: a wide size range (small spheres next to large ones; the stable step is set
/// by the smallest).
#[test]
fn dem_radius_ratio_5() {
    let r = run(
        "ratio5",
        &["specimen.radius_ratio=5.0", "stop.max_strain=0.004"],
    );
    assert_stable(&r, "Rmax/Rmin = 5");
}

/// dt at 0.95 of the critical step: `timestep_safety` 0.95 of the P-wave estimate's 1.0.
#[test]
fn dem_time_step_at_095_of_critical() {
    let r = run(
        "dt095",
        &["method.timestep_safety=0.95", "stop.max_strain=0.004"],
    );
    assert_stable(&r, "dt = 0.95 critical");
}

/// A platen 10× the seed's speed (0.25 m/s instead of 0.025 m/s), to the post-peak stop.
#[test]
fn dem_platen_ten_times_faster() {
    let r = run("fast", &["loading.rate=Velocity(0.25)"]);
    assert_stable(&r, "platen 10x");
    assert!(r.summary.peak_stress > 1e7);
}

/// Post-peak to 20 % strain (no post-peak stop).
#[test]
fn dem_post_peak_to_20_percent_strain() {
    let r = run(
        "postpeak",
        &[
            "stop.post_peak_fraction=None",
            "stop.max_strain=0.2",
            "loading.rate=Velocity(1.0)",
            "output.curve_every=500",
        ],
    );
    assert_stable(&r, "post-peak 20 %");
    assert_eq!(r.summary.stop, StopReason::MaxStrain);
}
