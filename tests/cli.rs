//! End-to-end tests of the `saxum` command line and the run folder.

use saxum::run::{run_scene, RunOptions};
use saxum::scene;
use saxum_core::record::{read_cracks, read_curve};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn saxum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_saxum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ron_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

#[test]
fn check_passes_on_every_shipped_scene() {
    let files = ron_files(&root().join("configs"));
    assert!(files.len() >= 5);
    let out = saxum().arg("check").args(&files).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_scenes_exit_nonzero_with_file_line_and_field_never_panic() {
    for f in ron_files(&root().join("tests/scenes/bad")) {
        let out = saxum().arg("check").arg(&f).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!out.status.success(), "{name} passed check");
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name} panicked: {err}");
        assert!(
            err.contains(&format!("{name}:")),
            "{name}: no file:line in {err}"
        );
        // The same errors stop `run` and `info` before any work.
        let out = saxum().arg("run").arg(&f).output().unwrap();
        assert!(
            !out.status.success() && !String::from_utf8_lossy(&out.stderr).contains("panicked")
        );
    }
    // A scene that does not exist, and a bad --set.
    let out = saxum()
        .args(["check", "no/such/scene.ron"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let good = root().join("tests/scenes/good/small-dem.ron");
    let out = saxum()
        .arg("check")
        .arg(&good)
        .args(["--set", "method.young=-3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("method.Dem.young"),
        "{err}"
    );
}

fn small_scene(sets: &[&str]) -> scene::LoadedScene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    scene::load_with(&root().join("tests/scenes/good/small-dem.ron"), &sets).unwrap()
}

#[test]
fn run_writes_a_complete_run_folder() {
    let dir = tmp("folder");
    let out = saxum()
        .arg("run")
        .arg(root().join("tests/scenes/good/small-dem.ron"))
        .arg("--out")
        .arg(&dir)
        .args([
            "--set",
            "stop.max_steps=3000",
            "--set",
            "output.snapshot_every=1000",
        ])
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "scene.ron",
        "curve.csv",
        "cracks.csv",
        "summary.json",
        "report.md",
        "analysis.json",
        "vtu/particles.pvd",
        "vtu/bonds.pvd",
        "figures/stress_strain.png",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    // The resolved scene parses and carries the override.
    let resolved = scene::load(&dir.join("scene.ron")).unwrap();
    assert_eq!(resolved.scene.stop.max_steps, 3000);
    let curve = read_curve(&std::fs::read_to_string(dir.join("curve.csv")).unwrap()).unwrap();
    assert_eq!(curve.last().unwrap().step, 3000);
    assert!(
        curve.last().unwrap().sig[0] > 0.0,
        "the platens compress the specimen"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 3000);
    assert_eq!(summary["particles"], 500);
    assert!(
        summary["performance"]["particle_steps_per_s"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // No temporary file is left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.ends_with(".tmp"), "left {n}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// One run on a pool of `threads`; returns the run folder.
fn run_with_threads(threads: usize, name: &str) -> PathBuf {
    let dir = tmp(name);
    let loaded = small_scene(&[
        "stop.max_steps=4000",
        "output.snapshot_every=2000",
        "output.plots=false",
    ]);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        run_scene(
            &loaded,
            &RunOptions {
                out: Some(dir.clone()),
                ..Default::default()
            },
        )
        .unwrap()
    });
    dir
}

#[test]
fn outputs_are_in_id_order_and_independent_of_thread_count() {
    let a = run_with_threads(1, "t1");
    let b = run_with_threads(2, "t2");
    let read = |d: &Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    // Curves and crack logs are identical (bit for bit: same text).
    assert_eq!(read(&a, "curve.csv"), read(&b, "curve.csv"));
    assert_eq!(read(&a, "cracks.csv"), read(&b, "cracks.csv"));
    read_cracks(&read(&a, "cracks.csv")).unwrap();
    // Particle snapshots list particles in original id order, with identical data.
    let fa = saxum_analysis::vtu::read_vtu(&a.join("vtu/particles_000004000.vtu")).unwrap();
    let fb = saxum_analysis::vtu::read_vtu(&b.join("vtu/particles_000004000.vtu")).unwrap();
    let ids = fa.ids();
    assert_eq!(ids, (0..ids.len() as u32).collect::<Vec<_>>());
    assert_eq!(
        fa.points, fb.points,
        "positions differ between 1 and 2 threads"
    );
    for (name, arr) in &fa.point_data {
        let bits = |a: &saxum_analysis::vtu::Array| -> Vec<u64> {
            a.values.iter().map(|x| x.to_bits()).collect()
        };
        assert!(
            bits(arr) == bits(&fb.point_data[name]),
            "array {name} differs between 1 and 2 threads"
        );
    }
    // The first snapshot's positions are the generated specimen in its own (id) order.
    let l = small_scene(&[]);
    let sp = saxum_core::specimen::generate(&l.scene.specimen, l.scene.seed, &l.base_dir).unwrap();
    let f1 = saxum_analysis::vtu::read_vtu(&a.join("vtu/particles_000000001.vtu")).unwrap();
    let disp = &f1.point_data["displacement"];
    assert_eq!(disp.components, 3);
    for (k, c) in sp.centers.iter().enumerate() {
        let d = saxum_core::Vec3::new(
            disp.values[3 * k],
            disp.values[3 * k + 1],
            disp.values[3 * k + 2],
        );
        let p0 = f1.points[k] - d;
        assert!((p0 - c).norm() < 1e-12, "particle {k} is out of id order");
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn fit_reports_the_unified_envelope_of_dunham_dolomite() {
    let csv = root().join("crates/analysis/tests/data/dunham-dolomite-true-triaxial.csv");
    let out = saxum().arg("fit").arg(&csv).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("52 failure points"), "{text}");
    let line = text
        .lines()
        .find(|l| l.starts_with("nonlinear unified"))
        .unwrap();
    let f: Vec<&str> = line.split_whitespace().collect();
    let b: f64 = f[2].parse().unwrap();
    let rms: f64 = f.last().unwrap().parse().unwrap();
    assert!(
        b > 0.2 && b < 0.8,
        "b = {b}: the intermediate stress matters for dolomite"
    );
    assert!(rms < 40.0, "RMS {rms} MPa");
    // A run folder without a curve is an error, not a panic.
    let out = saxum()
        .args(["fit", "/nonexistent-run-a", "/nonexistent-run-b"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

/// An imported packing with two coincident spheres (one line repeated; their interaction has
/// no normal, and the run would go unstable) is refused by `check` and by `run` before any
/// work, naming the packing file and both lines; `run` writes no run folder.
#[test]
fn an_import_with_coincident_spheres_is_refused_up_front() {
    let dir = tmp("coincident");
    std::fs::create_dir_all(&dir).unwrap();
    let packing = dir.join("dup.xyzr");
    let out = saxum()
        .arg("export")
        .arg(root().join("tests/scenes/good/small-dem.ron"))
        .arg(&packing)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&packing).unwrap();
    let repeated = text.lines().nth(3).unwrap().to_string();
    let n = text.lines().count();
    std::fs::write(&packing, format!("{text}{repeated}\n")).unwrap();
    let scene = std::fs::read_to_string(root().join("tests/scenes/good/small-dem.ron"))
        .unwrap()
        .replace(
            "Packing(shape: Box(size: (0.1, 0.2, 0.1)), count: 500, radius_ratio: 2.0)",
            "Import(path: \"dup.xyzr\")",
        );
    let scene_path = dir.join("dup.ron");
    std::fs::write(&scene_path, scene).unwrap();
    let want = format!(
        "dup.xyzr:4 and line {}: the spheres have the same centre",
        n + 1
    );
    for cmd in ["check", "run"] {
        let out = saxum()
            .arg(cmd)
            .arg(&scene_path)
            .arg("--set")
            .arg("output.dir=\"run\"")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd}: {err}");
        assert!(
            err.contains("dup.ron:5:") && err.contains(&want),
            "{cmd}: {err}"
        );
    }
    assert!(!dir.join("run").exists() && !std::path::Path::new("run").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder that holds an earlier run is refused (named, with the way out); with
/// `--overwrite` the earlier run's files (frames included) are removed first and a user's own
/// file is kept.
#[test]
fn run_refuses_an_earlier_run_unless_overwrite() {
    let dir = tmp("overwrite");
    let run = |extra: &[&str], steps: &str| {
        saxum()
            .arg("run")
            .arg(root().join("tests/scenes/good/small-dem.ron"))
            .arg("--out")
            .arg(&dir)
            .args(["--set", &format!("stop.max_steps={steps}")])
            .args([
                "--set",
                "output.plots=false",
                "--set",
                "output.snapshot_every=300",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(run(&[], "600").status.success());
    assert!(dir.join("vtu/particles_000000600.vtu").is_file());
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(dir.join("vtu/keep.dat"), "mine").unwrap();
    let out = run(&[], "300");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&dir.display().to_string())
            && err.contains("earlier run")
            && err.contains("--overwrite")
            && err.contains("resume"),
        "{err}"
    );
    // Nothing was touched.
    assert!(dir.join("vtu/particles_000000600.vtu").is_file());
    let out = run(&["--overwrite"], "300");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !dir.join("vtu/particles_000000600.vtu").exists(),
        "a stale frame stayed"
    );
    assert!(dir.join("vtu/particles_000000300.vtu").is_file());
    assert_eq!(
        std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("vtu/keep.dat")).unwrap(),
        "mine"
    );
    let pvd = std::fs::read_to_string(dir.join("vtu/particles.pvd")).unwrap();
    assert!(!pvd.contains("000000600"), "{pvd}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// One process at a time writes a run folder: while a run lives, a second `run --overwrite`
/// and a `resume` of its folder are refused with the owner's pid and leave its files alone;
/// after the owner is killed (`kill -9`, its lock left behind) the stale lock is taken over.
#[test]
fn a_live_run_folder_is_locked_and_a_killed_runs_lock_is_taken_over() {
    let dir = tmp("lock");
    let run = |steps: &str| {
        let mut c = saxum();
        c.arg("run")
            .arg(root().join("tests/scenes/good/small-dem.ron"))
            .arg("--out")
            .arg(&dir)
            .args(["--threads", "1", "--overwrite"])
            .args(["--set", &format!("stop.max_steps={steps}")])
            .args([
                "--set",
                "stop.max_strain=None",
                "--set",
                "stop.post_peak_fraction=None",
            ])
            .args(["--set", "output.plots=false"]);
        c
    };
    let mut first = run("100000000")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = dir.join(saxum::lock::FILE);
    let t0 = std::time::Instant::now();
    while !dir.join("curve.csv").exists() {
        assert!(t0.elapsed().as_secs() < 120, "the first run never started");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(lock.is_file());
    let scene_before = std::fs::read(dir.join("scene.ron")).unwrap();
    for out in [
        run("300").output().unwrap(),
        saxum().arg("resume").arg(&dir).output().unwrap(),
    ] {
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("being written by saxum process") && err.contains(&first.id().to_string()),
            "{err}"
        );
    }
    assert!(
        dir.join("curve.csv").is_file(),
        "the live run's files were touched"
    );
    assert_eq!(std::fs::read(dir.join("scene.ron")).unwrap(), scene_before);
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(lock.is_file(), "a killed run leaves its lock");
    let out = run("300").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!lock.exists(), "the lock is removed at the end of a run");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The packing cache: `saxum info` generates a 1,000-sphere packing and stores it, says so,
/// then reuses it; the run on the reused packing gives the same curve as with the cache off.
#[test]
fn info_says_whether_the_packing_was_generated_or_reused() {
    let cache = tmp("cache");
    let scene = root().join("tests/scenes/good/small-dem.ron");
    let sets = ["--set", "specimen.Packing.count=1000"];
    let info = || {
        let out = saxum()
            .arg("info")
            .arg(&scene)
            .args(sets)
            .env("SAXUM_CACHE_DIR", &cache)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        text.lines()
            .find(|l| l.starts_with("specimen "))
            .unwrap_or_else(|| panic!("{text}"))
            .to_string()
    };
    let first = info();
    assert!(
        first.contains("generated in") && first.contains("cached as"),
        "{first}"
    );
    let second = info();
    assert!(second.contains("reused from the packing cache"), "{second}");
    let curve = |cache_env: &std::ffi::OsStr, name: &str| {
        let dir = tmp(name);
        let out = saxum()
            .arg("run")
            .arg(&scene)
            .args(sets)
            .args(["--out"])
            .arg(&dir)
            .args(["--set", "stop.max_steps=400", "--set", "output.plots=false"])
            .env("SAXUM_CACHE_DIR", cache_env)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let c = std::fs::read(dir.join("curve.csv")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        c
    };
    assert_eq!(
        curve(cache.as_os_str(), "cached-run"),
        curve("off".as_ref(), "fresh-run")
    );
    let _ = std::fs::remove_dir_all(&cache);
}

/// `saxum info` prints the method's resolved settings: the GPD momentum form chosen by
/// `Auto` on a packing, or the scene's own choice.
#[test]
fn info_prints_the_resolved_method_settings() {
    let info = |sets: &[&str]| {
        let mut c = saxum();
        c.arg("info")
            .arg(root().join("tests/scenes/good/small-gpd-packing.ron"))
            .env("SAXUM_CACHE_DIR", "off");
        for s in sets {
            c.args(["--set", s]);
        }
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let auto = info(&[]);
    assert!(
        auto.contains("momentum        Consistent, by Auto"),
        "{auto}"
    );
    assert!(auto.contains("smoothing       CubicSpline"), "{auto}");
    let sym = info(&["method.momentum=Symmetric"]);
    assert!(sym.contains("momentum        Symmetric ("), "{sym}");
    // The crack-band softening: its energies, the band on the packing's cells, the range of
    // the tensile softening ratios and the particles at the snap-back limit.
    let crit = "method.criterion=Some(MohrCoulomb(cohesion: 30e6, friction_deg: 30.0, \
                tensile_strength: 5e6))";
    let band = info(&[
        crit,
        "method.damage.softening=Linear(fracture_energy: 50.0, compressive_fracture_energy: 5000.0)",
    ]);
    assert!(
        band.contains(
            "softening       Linear crack band, G_f = 50 J/m², G_c = 5000 J/m², band h = 2·V_i^(1/3)"
        ) && band.contains("0 of 1000 particles at the snap-back limit"),
        "{band}"
    );
    let drop = info(&[crit]);
    assert!(drop.contains("softening       Drop (RFPA"), "{drop}");
}

/// A crack-band law whose softening strain would fall below the threshold strain on the
/// specimen's largest cell (snap-back) is refused before the run, naming the field.
#[test]
fn crack_band_beyond_the_snap_back_limit_is_refused() {
    let out = saxum()
        .arg("check")
        .arg(root().join("tests/scenes/good/small-gpd-packing.ron"))
        .args([
            "--set",
            "method.criterion=Some(MohrCoulomb(cohesion: 30e6, friction_deg: 30.0, \
             tensile_strength: 5e6))",
            "--set",
            "method.damage.softening=Linear(fracture_energy: 5.0, compressive_fracture_energy: 5000.0)",
        ])
        .env("SAXUM_CACHE_DIR", "off")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("method.Gpd.damage.softening.Linear.fracture_energy")
            && err.contains("snap-back")
            && err.contains("got 5"),
        "{err}"
    );
}

/// Plausibility warnings reach stderr from `check` (which still succeeds), located.
#[test]
fn check_prints_located_plausibility_warnings() {
    let f = root().join("tests/scenes/warn/young-16.ron");
    let out = saxum().arg("check").arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: ")
            && err.contains("young-16.ron:8:")
            && err.contains("method.Dem.young"),
        "{err}"
    );
}

/// `--threads` far beyond the cores is refused up front, naming the flag.
#[test]
fn absurd_thread_counts_are_refused_up_front() {
    for n in ["100000", "0"] {
        let out = saxum()
            .arg("run")
            .arg(root().join("tests/scenes/good/small-dem.ron"))
            .args(["--threads", n, "--out", "/nonexistent/never-written"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("--threads") && err.contains(n), "{err}");
        assert!(!err.contains("Resource temporarily unavailable"), "{err}");
    }
}

/// The small DEM scene under every SIMD path this CPU supports (`SAXUM_SIMD`): the same
/// `curve.csv` and `cracks.csv` bit for bit (the paths differ only in speed; the law's fused
/// products are correctly rounded on each), and `summary.json` names the path. A path name
/// that does not exist is refused before any work.
#[test]
fn every_simd_path_gives_the_same_run() {
    use saxum_core::simd::Level;
    let run = |level: Level| {
        let dir = tmp(&format!("simd-{}", level.name()));
        let out = saxum()
            .arg("run")
            .arg(root().join("tests/scenes/good/small-dem.ron"))
            .arg("--out")
            .arg(&dir)
            .args([
                "--set",
                "stop.max_steps=1500",
                "--set",
                "output.plots=false",
            ])
            .args(["--threads", "2"])
            .env("SAXUM_SIMD", level.name())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{level:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
        let summary: serde_json::Value = serde_json::from_str(&read("summary.json")).unwrap();
        assert_eq!(summary["performance"]["simd"], level.describe());
        let files = (read("curve.csv"), read("cracks.csv"));
        let _ = std::fs::remove_dir_all(&dir);
        files
    };
    let levels = Level::all_supported();
    let base = run(Level::Baseline);
    assert!(base.0.lines().count() > 20, "{}", base.0);
    for &l in &levels[1..] {
        let got = run(l);
        assert!(got.0 == base.0, "curve.csv differs on {l:?}");
        assert!(got.1 == base.1, "cracks.csv differs on {l:?}");
    }
    let out = saxum()
        .args(["info", "no/such/scene.ron"])
        .env("SAXUM_SIMD", "avx9")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("SAXUM_SIMD") && err.contains("avx9"), "{err}");
    // A level this CPU lacks is refused, not run.
    if let Some(l) = Level::ALL.into_iter().find(|l| !l.supported()) {
        let out = saxum()
            .args(["info", "no/such/scene.ron"])
            .env("SAXUM_SIMD", l.name())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("lacks"), "{err}");
    }
}

/// Output to a closed pipe (`saxum info SCENE | head -1`) ends the process quietly, never
/// with a panic message (status 141, or 0 when everything fit in the pipe before it closed).
#[test]
fn a_closed_stdout_ends_quietly_without_a_panic() {
    use std::process::Stdio;
    let scene = root().join("configs/andesite-ucs-dem-smoke.ron");
    for cmd in ["info", "check"] {
        let mut child = saxum()
            .arg(cmd)
            .arg(&scene)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{cmd}: {err}");
        let code = o.status.code();
        assert!(
            code == Some(141) || code == Some(0),
            "{cmd}: {code:?} {err}"
        );
    }
}

/// `saxum info --pilot` runs the scene on 1/8 of the particles and estimates the steps from
/// its simulated time: on the Dunham true-triaxial GPD cube at 8³ (Weibull m = 8.7, stop at
/// a post-peak drop) the estimate is within 50% of the steps the run takes (measured +12%:
/// 4,214 against 3,775) and closer than the estimate to the strain limit (13,364).
#[test]
fn the_pilot_estimates_the_steps_of_a_run_that_stops_after_its_peak() {
    let scene = root().join("configs/dunham-true-triaxial-gpd.ron");
    let sets = ["--set", "specimen.spacing=0.0125", "--threads", "1"];
    let out = saxum()
        .args(["info", "--pilot"])
        .arg(&scene)
        .args(sets)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let estimates: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("estimated "))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(estimates.len(), 2, "{text}");
    assert!(text.contains("pilot           64 particles"), "{text}");
    let dir = tmp("pilot-run");
    let st = saxum()
        .arg("run")
        .arg(&scene)
        .args(sets)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let steps = summary["steps"].as_f64().unwrap();
    let (strain, pilot) = (estimates[0] / steps, estimates[1] / steps);
    println!("steps {steps}: strain-limit estimate ×{strain:.2}, pilot estimate ×{pilot:.2}");
    assert!((0.67..1.5).contains(&pilot), "pilot estimate ×{pilot}");
    assert!(
        (pilot - 1.0).abs() < (strain - 1.0).abs(),
        "{pilot} {strain}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
