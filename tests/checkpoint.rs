//! Checkpoint and resume: a run interrupted (in process, and by SIGTERM on the real binary)
//! and resumed writes the same bytes as the run never stopped, for both methods; refusals of
//! checkpoints that do not belong to the folder.

use saxum::checkpoint::{resume, FILE};
use saxum::run::{run_scene, RunOptions, RunResult, StopReason};
use saxum::scene::{self, LoadedScene};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The small DEM scene, made to crack within its 3000 steps and to stop by the post-peak
/// rule (whose persistence counter is then part of the state) at step 2664.
const DEM_SETS: [&str; 6] = [
    "stop.max_steps=3000",
    "method.tensile_strength=2e6",
    "method.cohesion=20e6",
    "loading.rate=Velocity(0.1)",
    "output.snapshot_every=1000",
    "output.plots=false",
];

fn dem_scene() -> LoadedScene {
    let sets: Vec<String> = DEM_SETS.iter().map(|s| s.to_string()).collect();
    scene::load_with(&root().join("tests/scenes/good/small-dem.ron"), &sets).unwrap()
}

/// A GPD lattice of 6³ particles: true-triaxial servo stages (consolidation, σ2 raise), then
/// axial loading that damages and cracks it from step ~1060 on; kernel-gradient cache,
/// Weibull heterogeneity, mirror walls, artificial viscosity and stress (their energy
/// columns carried across the checkpoint).
const GPD_SCENE: &str = r#"Scene(
    name: "ckpt-gpd",
    seed: 5,
    specimen: Lattice(shape: Box(size: (0.012, 0.012, 0.012)), kind: SimpleCubic, spacing: 0.002),
    material: (density: 3000.0),
    method: Gpd((
        young: 12.5e9,
        poisson: 0.2,
        criterion: NonlinearUnified(sigma_c: 86e6, m: 10.0, s: 1.0, b: 0.5, tensile_strength: 8.9e6),
        damage: (residual: 0.1),
        heterogeneity: (m: 3.0),
        gradient_refresh: 0.01,
    )),
    loading: TrueTriaxial(
        axis1: Y, axis2: X, sigma2: 10e6, sigma3: 5e6,
        rate: StrainRate(150.0), ramp_time: 0.0001,
        servo: (ramp_time: 0.00005),
    ),
    effects: [
        ArtificialViscosity(alpha: 1.0, beta: 1.0),
        ArtificialStress(epsilon: 0.3, n: 4.0),
        KernelCorrection,
    ],
    stop: (max_steps: 1500),
    output: (curve_every: 20, snapshot_every: 500, plots: false),
)
"#;

fn gpd_scene() -> LoadedScene {
    let dir = tmp("gpd-scene");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ckpt-gpd.ron");
    std::fs::write(&path, GPD_SCENE).unwrap();
    scene::load(&path).unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn run(loaded: &LoadedScene, dir: &Path, threads: usize, stop_at: Option<u64>) -> RunResult {
    let opts = RunOptions {
        out: Some(dir.to_path_buf()),
        interrupt_after: stop_at,
        ..Default::default()
    };
    in_pool(threads, || run_scene(loaded, &opts)).unwrap()
}

fn resume_in(dir: &Path, threads: usize, stop_at: Option<u64>) -> RunResult {
    let opts = RunOptions {
        interrupt_after: stop_at,
        ..Default::default()
    };
    in_pool(threads, || resume(dir, &opts)).unwrap()
}

/// The files of a run folder that are results (all but the checkpoint), relative paths.
fn result_files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for sub in [Path::new(""), Path::new("vtu")] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() && e.file_name() != FILE {
                v.push(sub.join(e.file_name()));
            }
        }
    }
    v.sort();
    v
}

/// summary.json without its timing figures.
fn summary_results(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("performance");
    v
}

/// Same result files, byte for byte (summary.json: every field but the timings).
fn assert_same_outputs(reference: &Path, resumed: &Path) {
    let files = result_files(reference);
    assert_eq!(files, result_files(resumed), "the same files");
    assert!(files.iter().any(|f| f.starts_with("vtu")), "frames written");
    for f in &files {
        if f == Path::new("summary.json") {
            assert_eq!(summary_results(reference), summary_results(resumed));
        } else {
            let (a, b) = (
                std::fs::read(reference.join(f)).unwrap(),
                std::fs::read(resumed.join(f)).unwrap(),
            );
            assert!(a == b, "{} differs", f.display());
        }
    }
}

/// What an interrupted run leaves: the checkpoint, summary.json with stop `Interrupted`, and
/// curve.csv and cracks.csv that are complete prefixes of the uninterrupted run's.
fn assert_interrupted(reference: &Path, dir: &Path, step: u64) {
    assert!(dir.join(FILE).is_file());
    let summary = summary_results(dir);
    assert_eq!(summary["stop"], "Interrupted");
    assert_eq!(summary["steps"], step);
    for f in ["curve.csv", "cracks.csv"] {
        let part = std::fs::read(dir.join(f)).unwrap();
        let full = std::fs::read(reference.join(f)).unwrap();
        if !full.starts_with(&part) {
            let (p, q) = (
                String::from_utf8_lossy(&part),
                String::from_utf8_lossy(&full),
            );
            for (k, (a, b)) in p.lines().zip(q.lines()).enumerate() {
                if a != b {
                    panic!("{f} line {k}: {a}\n vs {b}");
                }
            }
        }
        assert!(
            part.ends_with(b"\n") && full.starts_with(&part),
            "{f} is not a prefix"
        );
    }
    let curve =
        saxum_core::record::read_curve(&std::fs::read_to_string(dir.join("curve.csv")).unwrap())
            .unwrap();
    assert!(curve.last().unwrap().step <= step);
}

fn dem_reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = tmp("dem-ref");
        let r = run(&dem_scene(), &dir, 2, None);
        assert_eq!(r.summary.stop, StopReason::PostPeakDrop);
        assert!(r.summary.cracks.total() > 100);
        assert!(
            !dir.join(FILE).exists(),
            "a finished run keeps no checkpoint"
        );
        dir
    })
}

#[test]
fn dem_run_interrupted_twice_and_resumed_is_byte_identical() {
    let reference = dem_reference();
    let dir = tmp("dem-parts");
    let loaded = dem_scene();
    // At a frame step before the first crack, then during the post-peak count; thread counts
    // differ between the parts.
    let r = run(&loaded, &dir, 1, Some(1000));
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    assert_interrupted(reference, &dir, 1000);
    let r = resume_in(&dir, 2, Some(2650));
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    assert_interrupted(reference, &dir, 2650);
    let r = resume_in(&dir, 1, None);
    assert_eq!(r.summary.stop, StopReason::PostPeakDrop);
    assert!(!dir.join(FILE).exists());
    assert_same_outputs(reference, &dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gpd_run_interrupted_twice_and_resumed_is_byte_identical() {
    let loaded = gpd_scene();
    let reference = tmp("gpd-ref");
    let r = run(&loaded, &reference, 2, None);
    assert!(r.summary.cracks.total() > 100);
    let last = r.curve.last().unwrap();
    assert!(
        last.viscosity > 0.0 && last.artificial_stress != 0.0,
        "{last:?}"
    );
    let dir = tmp("gpd-parts");
    // During the σ2 servo stage at a frame step, then while the specimen cracks.
    let r = run(&loaded, &dir, 2, Some(500));
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    assert_interrupted(&reference, &dir, 500);
    let r = resume_in(&dir, 1, Some(1123));
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    assert_interrupted(&reference, &dir, 1123);
    let r = resume_in(&dir, 2, None);
    assert_eq!(r.summary.stop, StopReason::MaxSteps);
    assert_same_outputs(&reference, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&reference);
}

/// The DEM case on the binary, as `saxum run SCENE --out DIR --threads 1 <args>`.
fn dem_command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_saxum"));
    c.arg("run")
        .arg(root().join("tests/scenes/good/small-dem.ron"))
        .arg("--out")
        .arg(dir)
        .args(["--threads", "1"])
        .args(args);
    for s in DEM_SETS {
        c.args(["--set", s]);
    }
    c
}

/// Waits until `path` exists.
fn wait_for(path: &Path) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// `kill -9` after the first periodic checkpoint (`--checkpoint-every 200` steps): the lines
/// and frames written after it are superseded on resume, which completes to the outputs of the
/// run never stopped.
#[test]
fn kill_9_after_a_periodic_checkpoint_resumes_identically() {
    let reference = dem_reference();
    let dir = tmp("dem-kill9");
    let mut child = dem_command(&dir, &["--checkpoint-every", "200"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&dir.join(FILE));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "killed before the end");
    assert!(!dir.join("summary.json").exists());
    let curve = std::fs::read(dir.join("curve.csv")).unwrap();
    assert!(curve.ends_with(b"\n"));
    let out = Command::new(env!("CARGO_BIN_EXE_saxum"))
        .arg("resume")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_outputs(reference, &dir);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The real binary under SIGTERM: exits 143 after writing the checkpoint, complete curve.csv
/// and summary.json (stop Interrupted); the temporary file a `kill -9` leaves is removed on
/// resume; `saxum resume` completes to the outputs of the run never stopped.
#[test]
fn sigterm_writes_a_checkpoint_and_resume_completes_identically() {
    let reference = dem_reference();
    let dir = tmp("dem-sigterm");
    let child = dem_command(&dir, &[])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // curve.csv appears when the time loop starts (its first row).
    wait_for(&dir.join("curve.csv"));
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{err}");
    assert!(
        err.contains("interrupted at step") && err.contains("saxum resume"),
        "{err}"
    );
    let summary = summary_results(&dir);
    let step = summary["steps"].as_u64().unwrap();
    assert!(
        step < 2664,
        "the run was interrupted, not finished: {summary}"
    );
    assert_interrupted(reference, &dir, step);
    // What `kill -9` during an atomic write leaves (a PID above the kernel's limit).
    let stale = dir.join(".curve.csv.99999999.tmp");
    std::fs::write(&stale, "half a file").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_saxum"))
        .arg("resume")
        .arg(&dir)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!stale.exists() && err.contains("removed"), "{err}");
    assert_same_outputs(reference, &dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_refuses_what_does_not_belong_to_the_folder() {
    let dir = tmp("refuse");
    let r = run(&dem_scene(), &dir, 1, Some(20));
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    let err = |dir: &Path| match in_pool(1, || resume(dir, &RunOptions::default())) {
        Ok(_) => panic!("resumed"),
        Err(e) => e,
    };
    // An edited scene.ron.
    let scene_ron = dir.join("scene.ron");
    let text = std::fs::read_to_string(&scene_ron).unwrap();
    std::fs::write(&scene_ron, text.replace("seed: 7", "seed: 8")).unwrap();
    let e = err(&dir);
    assert!(
        e.contains("another scene") && e.contains("scene.ron"),
        "{e}"
    );
    std::fs::write(&scene_ron, &text).unwrap();
    // A file that is not a checkpoint, and a truncated one.
    let ck = dir.join(FILE);
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, b"not a checkpoint").unwrap();
    assert!(err(&dir).contains("not a Saxum checkpoint"));
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).unwrap();
    let e = err(&dir);
    assert!(e.contains(FILE) && e.contains("state"), "{e}");
    // The intact checkpoint still resumes; the finished run has none left.
    std::fs::write(&ck, &bytes).unwrap();
    let r = resume_in(&dir, 1, Some(40));
    assert_eq!(r.summary.steps, 40);
    let r = resume_in(&dir, 1, None);
    assert_eq!(r.summary.stop, StopReason::PostPeakDrop);
    let e = err(&dir);
    assert!(e.contains(FILE) && e.contains("finished"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Cost of a checkpoint of the main scene (`configs/andesite-ucs-dem.ron`, 10,000 spheres),
/// after 300 steps: size of the solver state and of `checkpoint.bin`, time to serialise, to
/// write and fsync, and to restore. Figures in docs/validation.md. Run with
/// `cargo test --release --test checkpoint -- --ignored --nocapture`.
#[test]
#[ignore = "10,000 spheres: a measurement, not a check"]
fn main_scene_checkpoint_cost() {
    let loaded = scene::load_with(
        &root().join("configs/andesite-ucs-dem.ron"),
        &["output.plots=false".to_string()],
    )
    .unwrap();
    let dir = tmp("main-scene");
    let r = in_pool(1, || {
        run_scene(
            &loaded,
            &RunOptions {
                out: Some(dir.clone()),
                interrupt_after: Some(300),
                ..Default::default()
            },
        )
    })
    .unwrap();
    assert_eq!(r.summary.stop, StopReason::Interrupted);
    let file = std::fs::metadata(dir.join(FILE)).unwrap().len();
    let mut sim = saxum::run::prepare(&loaded).unwrap();
    for _ in 0..300 {
        let dt = sim.solver.stable_dt();
        saxum::run::advance(&mut sim, dt);
    }
    let t = Instant::now();
    let state = sim.solver.save_state().unwrap();
    let t_save = t.elapsed().as_secs_f64();
    let t = Instant::now();
    saxum_core::io::write_atomic(&dir.join("state.bin"), &state).unwrap();
    let t_write = t.elapsed().as_secs_f64();
    let t = Instant::now();
    sim.solver.restore_state(&state).unwrap();
    let t_restore = t.elapsed().as_secs_f64();
    println!(
        "{} spheres, {} bonds: checkpoint.bin {:.2} MB (solver state {:.2} MB); serialise \
         {:.3} s, write+fsync {:.3} s, restore {:.3} s",
        r.summary.particles,
        r.summary.bonds_initial,
        file as f64 / 1e6,
        state.len() as f64 / 1e6,
        t_save,
        t_write,
        t_restore
    );
    let _ = std::fs::remove_dir_all(&dir);
}
