//! Stability suite (reduced sizes) and the energy balance of `curve.csv`: each hard case ends
//! with a clear status, no NaN, and bounded energy (kinetic + strain ≤ work supplied).

use saxum::run::{run_scene, RunOptions, RunResult, StopReason};
use saxum::scene;
use saxum_core::record::CurveRow;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("saxum-stab-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small GPD uniaxial test with Mohr–Coulomb damage (250 particles).
const SMALL_GPD: &str = r#"Scene(
    name: "small-gpd",
    seed: 1,
    specimen: Lattice(shape: Box(size: (0.05, 0.1, 0.05)), kind: SimpleCubic, spacing: 0.01),
    material: (density: 2700.0),
    method: Gpd((young: 30e9, poisson: 0.25,
        criterion: Some(MohrCoulomb(cohesion: 30e6, friction_deg: 30.0, tensile_strength: 5e6)))),
    loading: Uniaxial(axis: Y, rate: Velocity(0.5)),
    effects: [ArtificialViscosity(alpha: 1.0, beta: 1.0)],
    stop: (max_strain: 0.02, post_peak_fraction: 0.5, max_steps: 20000),
    output: (curve_every: 50, plots: false),
)"#;

fn run(name: &str, sets: &[&str]) -> RunResult {
    run_file(&root().join("tests/scenes/good/small-dem.ron"), name, sets)
}

fn run_gpd(name: &str, sets: &[&str]) -> RunResult {
    let dir = tmp(&format!("{name}-scene"));
    let path = dir.join("gpd.ron");
    std::fs::write(&path, SMALL_GPD).unwrap();
    run_file(&path, name, sets)
}

fn run_file(path: &std::path::Path, name: &str, sets: &[&str]) -> RunResult {
    let mut v: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    v.push("output.plots=false".into());
    v.push("output.cracks=false".into());
    let loaded = scene::load_with(path, &v).unwrap();
    let dir = tmp(name);
    run_scene(
        &loaded,
        &RunOptions {
            out: Some(dir),
            ..Default::default()
        },
    )
    .unwrap()
}

/// No NaN, a stop that is not a failure, and energy bounded by the energy supplied: the
/// stored energy never exceeds 1.25 × the work of the platens and body forces plus the
/// energy GPD's artificial stress supplied (−`artificial_stress`, 9 % of W in the tension
/// case: docs/validation.md), + 1 mJ; a blow-up exceeds it by orders of magnitude.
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
            row.artificial_stress,
        ];
        let mut all = row.sig.iter().chain(&row.eps).chain(&energies);
        assert!(
            all.all(|x| x.is_finite()),
            "{what}: non-finite row {}",
            row.step
        );
        let stored = row.kinetic + row.strain_energy;
        let supplied = (row.work + row.body_work).abs() - row.artificial_stress.min(0.0);
        assert!(
            stored <= 1.25 * supplied + 1e-3,
            "{what}: step {}: stored {stored:.4e} J > work {:.4e} J",
            row.step,
            row.work
        );
    }
}

/// Largest |energy_error| / work over the rows after the first quarter of the run (the
/// initial transient: the first platen contacts, where W is small).
fn worst_balance(rows: &[CurveRow]) -> f64 {
    let n = rows.len();
    rows[n / 4..]
        .iter()
        .filter(|r| r.work > 0.0)
        .map(|r| (r.energy_error / r.work).abs())
        .fold(0.0, f64::max)
}

/// The tolerance of the energy balance (docs/validation.md): |W − (ΔK + ΔU + D)| ≤ 1 % of W
/// after the initial transient, for the DEM with the energy-conserving shear increment and for
/// the GPD without artificial viscosity (measured on these specimens: DEM 1.2e-3 elastic,
/// 2.2e-3 cracking; GPD 8.4e-4 elastic, 2.0e-3 cracking).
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
        &[
            "method.shear_increment=ContactPoint",
            "stop.max_strain=0.006",
        ],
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

/// GPD in direct tension with the Monaghan–Gray artificial stress (the tensile-instability
/// remedy), to the post-peak stop.
#[test]
fn gpd_tension_with_artificial_stress() {
    let r = run_gpd(
        "gpd-tension",
        &[
            "loading=DirectTension(axis: Y, rate: Velocity(0.05), grip: 0.01, ramp_time: 1e-4)",
            "effects=[ArtificialViscosity(alpha: 1.0, beta: 1.0), ArtificialStress(epsilon: 0.3, n: 4.0)]",
            "stop.max_strain=0.01",
        ],
    );
    assert_stable(&r, "GPD tension");
    assert_eq!(r.summary.stop, StopReason::PostPeakDrop);
    assert!(r.summary.peak_stress > 1e6, "{}", r.summary.peak_stress);
}

/// GPD at σ3 = 150 MPa: a confining stress of five times the uniaxial strength.
#[test]
fn gpd_triaxial_at_150_mpa() {
    let r = run_gpd(
        "gpd-150",
        &[
            "loading=Triaxial(axis: Y, rate: Velocity(0.5), confining: 150e6)",
            "loading.servo.ramp_time=2e-4",
            "stop.max_strain=0.006",
        ],
    );
    assert_stable(&r, "GPD σ3 = 150 MPa");
    let last = r.curve.last().unwrap();
    assert!(
        (last.sig[2] - 150e6).abs() < 0.05 * 150e6,
        "σ3 = {}",
        last.sig[2]
    );
    assert!(r.summary.peak_stress > 150e6);
}

/// An imported packing whose spheres overlap (every radius 1.1×: overlaps up to ≈ 0.3 of the
/// smaller radius) is relaxed, not blown apart: the bonds are made at the initial distances,
/// so the overlaps are stress-free. One sphere grown 3× among the small ones overlaps its
/// neighbours by more than half their radius: the import refuses it up front, naming both
/// lines (`saxum_core::specimen::read_xyzr`).
#[test]
fn dem_overlapping_and_large_among_small_spheres_relax_or_are_refused() {
    let (path, _) = overlapping_packing("overlap", None);
    let r = run_file(&path, "overlap-run", &["stop.max_strain=0.004"]);
    assert_stable(&r, "overlapping spheres");
    // Relaxed: no kinetic energy at the start of loading beyond what the platens supplied.
    assert!(
        r.curve[1].kinetic <= r.curve[1].work.abs() + 1e-6,
        "{:?}",
        r.curve[1]
    );
    let (path, _) = overlapping_packing("overlap-large", Some(250));
    let e = scene::load_with(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("p.xyzr:") && e.contains("overlap") && e.contains("specimen.Import.path"),
        "{e}"
    );
}

/// The small DEM scene's packing with every radius 1.1× (and sphere `large` 3×), imported.
fn overlapping_packing(
    name: &str,
    large: Option<usize>,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = tmp(name);
    let packing = dir.join("p.xyzr");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_saxum"))
        .arg("export")
        .arg(root().join("tests/scenes/good/small-dem.ron"))
        .arg(&packing)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&packing).unwrap();
    let mut lines = Vec::new();
    let mut k = 0;
    for l in text.lines() {
        let f: Vec<f64> = l
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if l.starts_with('#') || f.len() != 4 {
            lines.push(l.to_string());
            continue;
        }
        let scale = if Some(k) == large { 3.0 } else { 1.1 };
        lines.push(format!("{} {} {} {}", f[0], f[1], f[2], f[3] * scale));
        k += 1;
    }
    std::fs::write(&packing, lines.join("\n") + "\n").unwrap();
    let scene = std::fs::read_to_string(root().join("tests/scenes/good/small-dem.ron"))
        .unwrap()
        .replace(
            "Packing(shape: Box(size: (0.1, 0.2, 0.1)), count: 500, radius_ratio: 2.0)",
            "Import(path: \"p.xyzr\")",
        );
    let path = dir.join("overlap.ron");
    std::fs::write(&path, scene).unwrap();
    (path, packing)
}

/// GPD energy balance, elastic (no criterion) and cracking (Mohr–Coulomb damage), with
/// viscous damping: |error| ≤ 1 % of W. The artificial viscosity is left out (its balance:
/// `gpd_energy_balance_with_artificial_viscosity`).
#[test]
fn gpd_energy_balance_elastic_and_cracking() {
    let elastic = run_gpd(
        "gpd-balance-elastic",
        &[
            "effects=[ViscousDamping(ratio: 0.2)]",
            "method.criterion=None",
            "stop.max_strain=0.004",
        ],
    );
    let cracking = run_gpd(
        "gpd-balance-cracking",
        &[
            "effects=[ViscousDamping(ratio: 0.2)]",
            "stop.max_strain=0.006",
        ],
    );
    for (r, what) in [(&elastic, "elastic"), (&cracking, "cracking")] {
        assert_stable(r, what);
        let worst = worst_balance(&r.curve);
        assert!(
            worst < BALANCE_TOL,
            "{what}: balance error {worst:.3e} of W"
        );
        let last = r.curve.last().unwrap();
        assert!(last.damped > BALANCE_TOL * last.work, "{what}: {last:?}");
    }
    assert_eq!(elastic.curve.last().unwrap().fracture, 0.0);
    let last = cracking.curve.last().unwrap();
    assert!(last.cracks_tensile + last.cracks_shear > 0);
    assert!(last.fracture > 0.5 * last.work, "{last:?}");
}

/// GPD energy balance with Monaghan's artificial viscosity as the only dissipation besides
/// damage: the viscosity's share is accounted pair by pair in the momentum pass and in the
/// wall-image pass (`viscosity` column). Measured (docs/validation.md): before the damage
/// the error is at most 2.4 % of the viscosity's share (0.08 % of W; without the image pairs
/// in the account 34 %), and |error| ≤ 0.30 % of W over the run (the post-peak rows: the
/// damage account's error), tolerance 0.5 % (0.93 % without the image pairs).
#[test]
fn gpd_energy_balance_with_artificial_viscosity() {
    let r = run_gpd(
        "gpd-balance-av",
        &[
            "effects=[ArtificialViscosity(alpha: 1.0, beta: 1.0)]",
            "stop.max_strain=0.006",
            "output.curve_every=10",
        ],
    );
    assert_stable(&r, "artificial viscosity");
    let rows = &r.curve[r.curve.len() / 4..];
    let intact: Vec<_> = rows.iter().filter(|r| r.fracture == 0.0).collect();
    assert!(intact.len() > 10, "{} rows before the damage", intact.len());
    for row in intact {
        assert!(
            row.viscosity > 0.0 && row.energy_error.abs() < 0.05 * row.viscosity,
            "{row:?}"
        );
    }
    let worst = worst_balance(&r.curve);
    assert!(
        worst < 0.5 * BALANCE_TOL,
        "artificial viscosity: balance error {worst:.3e} of W"
    );
}

/// GPD energy balance in direct tension with the Monaghan–Gray artificial stress as the only
/// effect: the work done against the artificial-stress pair forces is accounted in the
/// momentum pass (`artificial_stress` column, negative here: the term pulls the pairs in
/// tension together and supplies 9 % of W by the peak). Measured (docs/validation.md):
/// before the damage |error| ≤ 0.16 % of W (−9.2 % with the term left out of the account),
/// over the run ≤ 0.84 % (the post-peak rows: the damage account's error, 1.05 % in the same
/// test without the artificial stress); tolerances 0.5 % and 1.5 %.
#[test]
fn gpd_energy_balance_in_tension_with_artificial_stress() {
    let r = run_gpd(
        "gpd-balance-as",
        &[
            "loading=DirectTension(axis: Y, rate: Velocity(0.05), grip: 0.01, ramp_time: 1e-4)",
            "effects=[ArtificialStress(epsilon: 0.3, n: 4.0)]",
            "stop.max_strain=0.01",
            "output.curve_every=10",
        ],
    );
    assert_stable(&r, "GPD tension, artificial stress");
    assert_eq!(r.summary.stop, StopReason::PostPeakDrop);
    let rows = &r.curve[r.curve.len() / 4..];
    let intact: Vec<_> = rows.iter().filter(|r| r.fracture == 0.0).collect();
    assert!(intact.len() > 10, "{} rows before the damage", intact.len());
    for row in &intact {
        assert!(
            row.energy_error.abs() < 0.5 * BALANCE_TOL * row.work,
            "before the damage: {row:?}"
        );
    }
    // The artificial stress's share is far above the tolerance: leaving it out fails.
    let at_peak = intact.last().unwrap();
    assert!(
        at_peak.artificial_stress < -5.0 * BALANCE_TOL * at_peak.work,
        "{at_peak:?}"
    );
    assert!(r.curve.last().unwrap().fracture > 0.0);
    let worst = worst_balance(&r.curve);
    assert!(
        worst < 1.5 * BALANCE_TOL,
        "artificial stress: balance error {worst:.3e} of W"
    );
}
