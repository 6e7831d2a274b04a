//! `saxum sweep --emit-slurm` on a real Slurm cluster: the three-variant tiny study submitted
//! as a job array with `sbatch`, waited for with `squeue`/`scontrol`, and collected.
//!
//! Ignored by default: it needs a running cluster. `.ci/slurm-up` starts a one-node one
//! (root, Debian's slurm-wlm) and `.ci/run` runs this test between it and `.ci/slurm-down`:
//! `cargo test --release --test sweep_slurm -- --ignored`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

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

fn run(cmd: &mut Command) -> String {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e} (is Slurm installed? .ci/slurm-up)"));
    assert!(o.status.success(), "{cmd:?} failed:\n{}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
#[ignore = "needs a running Slurm cluster: .ci/slurm-up starts one, .ci/run runs this test"]
fn slurm_sweep_runs_on_a_real_cluster() {
    let out: PathBuf =
        std::env::temp_dir().join(format!("saxum-sweep-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let study = root().join("tests/sweep/tiny.ron");
    let saxum = || Command::new(env!("CARGO_BIN_EXE_saxum"));
    let slurm = out.join("slurm");
    run(saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--emit-slurm")
        .arg(&slurm)
        .args(["--threads", "1"]));
    let script = slurm.join("sweep.sbatch");
    let id = run(Command::new("sbatch").arg("--parsable").arg(&script));
    let id = id.trim().split(';').next().unwrap().to_string();
    assert!(
        !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()),
        "job id {id:?}"
    );

    // Wait until no task of the array is pending or running.
    let t0 = Instant::now();
    loop {
        let q = run(Command::new("squeue").args(["-h", "-j", &id, "-o", "%i %T"]));
        if q.trim().is_empty() {
            break;
        }
        if t0.elapsed() > Duration::from_secs(900) {
            let _ = Command::new("scancel").arg(&id).status();
            panic!("the array {id} did not finish in 15 min:\n{q}");
        }
        std::thread::sleep(Duration::from_secs(2));
    }
    // Every task completed with exit code 0 (scontrol keeps ended jobs for MinJobAge).
    let show = run(Command::new("scontrol").args(["show", "job", &id]));
    let states: Vec<&str> = show
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("JobState="))
        .collect();
    let codes: Vec<&str> = show
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("ExitCode="))
        .collect();
    assert_eq!(states, ["COMPLETED"; 3], "{show}");
    assert_eq!(codes, ["0:0"; 3], "{show}");
    for k in 0..3 {
        let log = slurm.join("logs").join(format!("{id}_{k}.out"));
        assert!(log.is_file(), "no task log {}", log.display());
    }

    // The collected table: three rows, the overrides in order.
    let o = saxum()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--collect")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("collected       3 of 3 runs"),
        "{}",
        text(&o)
    );
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c = head
        .iter()
        .position(|h| *h == "method.tensile_strength")
        .unwrap();
    let p = head.iter().position(|h| *h == "peak_sigma1_MPa").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let t: Vec<&str> = rows.iter().map(|r| r[c]).collect();
    assert_eq!(t, ["5e6", "10e6", "20e6"], "{csv}");
    assert!(
        rows.iter()
            .all(|r| r[p].parse::<f64>().is_ok_and(|x| x > 0.0)),
        "{csv}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
