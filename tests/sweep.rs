//! `saxum sweep` end to end on three tiny DEM variants: one run killed mid-way and resumed,
//! one left half-written and run again, the table, the Slurm script, and the refusals.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

fn saxum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_saxum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

const RUNS: [&str; 3] = [
    "0000-method.tensile_strength=5e6",
    "0001-method.tensile_strength=10e6",
    "0002-method.tensile_strength=20e6",
];

/// Waits until `cond` holds (or fails the test after two minutes, naming `what`).
fn wait_for(child: &mut Child, what: &str, cond: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        if let Ok(Some(st)) = child.try_wait() {
            panic!("the sweep ended ({st}) before {what}");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no {what} after 120 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_sweep_resumes_and_tabulates_three_variants() {
    let out = tmp("tiny");
    let study = root().join("tests/sweep/tiny.ron");
    let run = |k: usize| out.join("variants").join(RUNS[k]);
    // One run at a time, checkpoints every 5000 steps: run 1 is stopped after its first.
    let mut child = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .args([
            "--jobs",
            "1",
            "--threads",
            "1",
            "--checkpoint-every",
            "5000",
        ])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&mut child, "the checkpoint of run 1", || {
        run(0).join("summary.json").exists() && run(1).join("checkpoint.bin").exists()
    });
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let st = child.wait().unwrap();
    assert!(!st.success(), "a sweep stopped by SIGTERM must fail");
    // With 128 + SIGTERM, as a shell reports a command stopped by it (and as `saxum run` does).
    assert_eq!(st.code(), Some(143), "{st:?}");
    // The running run was asked to stop: it kept its checkpoint; run 2 never started.
    assert!(run(1).join("checkpoint.bin").exists());
    assert!(!run(2).exists());
    // A run killed without a checkpoint leaves a partial folder: it is run again.
    std::fs::create_dir_all(run(2)).unwrap();
    std::fs::write(run(2).join("curve.csv"), "step,time\n0,0\n").unwrap();

    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "1"])
        .output()
        .unwrap();
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("1 finished earlier, 2 to run"), "{log}");
    assert!(
        log.contains(&format!("[{}] resumes from its checkpoint", RUNS[1])),
        "{log}"
    );
    assert!(
        log.contains(&format!(
            "[{}] runs again: it was stopped without a checkpoint",
            RUNS[2]
        )),
        "{log}"
    );
    assert!(!run(1).join("checkpoint.bin").exists());

    // The resumed run's outputs equal those of a clean run of its scene.
    let clean = out.join("clean");
    let o = saxum()
        .arg("run")
        .arg(out.join("scenes").join(format!("{}.ron", RUNS[1])))
        .arg("--out")
        .arg(&clean)
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for f in ["curve.csv", "cracks.csv", "scene.ron"] {
        let a = std::fs::read(run(1).join(f)).unwrap();
        let b = std::fs::read(clean.join(f)).unwrap();
        assert!(a == b, "{f} of the resumed run differs from a clean run's");
    }

    // The table: three rows with their overrides, the strength rising with the bond strength.
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}: {head:?}"))
    };
    let (c_t, c_peak, c_stop) = (
        col("method.tensile_strength"),
        col("peak_sigma1_MPa"),
        col("summary.stop"),
    );
    for key in [
        "E_GPa",
        "nu",
        "sigma_ci_MPa",
        "cracks_tensile",
        "wall_s",
        "particle_steps_per_s",
        "peak_memory_MB",
        "summary.performance.loop_s",
    ] {
        col(key);
    }
    // Every row of this study has no comma inside a field, so a plain split reads it.
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let t: Vec<&str> = rows.iter().map(|r| r[c_t]).collect();
    assert_eq!(t, ["5e6", "10e6", "20e6"]);
    let peak: Vec<f64> = rows.iter().map(|r| r[c_peak].parse().unwrap()).collect();
    assert!(
        peak[0] < peak[1] && peak[1] < peak[2],
        "peak σ1 {peak:?} MPa"
    );
    assert!(rows.iter().all(|r| r[c_stop] != "Interrupted"));
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        md.contains("| run | `method.tensile_strength` | E (GPa) |"),
        "{md}"
    );
    assert!(out
        .join("figures/sweep_method_tensile_strength.png")
        .is_file());

    // --collect rewrites the same table; --emit-slurm sizes an array of three tasks.
    let before = std::fs::read(out.join("study.csv")).unwrap();
    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--collect")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(out.join("study.csv")).unwrap(), before);
    let slurm = out.join("slurm");
    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--emit-slurm")
        .arg(&slurm)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let script = std::fs::read_to_string(slurm.join("sweep.sbatch")).unwrap();
    for needle in [
        "#SBATCH --array=0-2\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=",
        "#SBATCH --time=0-00:",
        "--variant \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(
            script.contains(needle),
            "the script lacks `{needle}`:\n{script}"
        );
    }
    // --check lists the runs: finished here; a study whose scenes changed runs them again.
    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--check")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(text(&o).matches("  finished").count(), 3, "{}", text(&o));
    let changed = out.join("changed.ron");
    let body = std::fs::read_to_string(&study).unwrap().replace(
        "\"../scenes/good/small-dem.ron\"",
        &format!(
            "{:?}",
            root()
                .join("tests/scenes/good/small-dem.ron")
                .display()
                .to_string()
        ),
    );
    std::fs::write(
        &changed,
        body.replace("output.plots=false", "output.curve_every=60"),
    )
    .unwrap();
    let o = saxum()
        .arg("sweep")
        .arg(&changed)
        .arg("--out")
        .arg(&out)
        .arg("--check")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        text(&o)
            .matches("runs again: its scene.ron is not this variant's scene")
            .count(),
        3,
        "{}",
        text(&o)
    );
    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .args(["--variant", "3"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("--variant 3: ") && text(&o).contains("has 3 runs (0 to 2)"),
        "{}",
        text(&o)
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn bad_studies_are_refused_at_their_entry_before_anything_runs() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let base = root().join("tests/scenes/good/small-dem.ron");
    let cases = [
        (
            // A value the base refuses: located at its entry of the axis.
            r#"Set(path: "method.tensile_strength", values: ["5e6", "-1"])"#,
            "axes[0].values[1]",
            "tensile_strength",
        ),
        (
            r#"Set(path: "method.tensile_strenght", values: ["5e6"])"#,
            "axes[0].values[0]",
            "expected one of",
        ),
        (
            r#"Effects(lists: [[Rotation], [Rotation, Rotation]])"#,
            "axes[0].lists[1]",
            "listed twice",
        ),
        (
            r#"Effects(block: "dem", lists: [[Rotation]])"#,
            "axes[0].block",
            "no method blocks",
        ),
    ];
    for (k, (axis, field, msg)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{k}.ron"));
        let body = format!(
            "Study(\n    name: \"bad\",\n    base: {:?},\n    axes: [\n        {axis},\n    ],\n)\n",
            base.display().to_string()
        );
        std::fs::write(&f, body).unwrap();
        let out = dir.join(format!("out{k}"));
        let o = saxum()
            .arg("sweep")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(
            err.contains(&f.display().to_string()) && err.contains(&format!("field `{field}`")),
            "{axis}: {err}"
        );
        assert!(err.contains(msg), "{axis}: {err}");
        assert!(err.contains(":5:"), "{axis}: not located on line 5: {err}");
        assert!(!out.exists(), "{axis}: the sweep wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
