//! `saxum sweep STUDY --emit-slurm DIR`: a Slurm job-array script, one run per array task.
//!
//! Each task runs `saxum sweep STUDY --out OUT --variant $SLURM_ARRAY_TASK_ID`, so it skips a
//! finished run and resumes an interrupted one like a local sweep; `saxum sweep STUDY
//! --collect` then writes the table from the run folders. One array has one resource
//! request, sized for the costliest run from its cost estimate ([`crate::cost`]: a burst of
//! real steps of every run here, at the task's thread count or this machine's cores if
//! fewer):
//!
//! * `--time` = 2 × (setup + expected steps × step time) + 5 min, at least 10 min (the
//!   margin covers slower cluster cores and the analysis at the end);
//! * `--mem` = 1.5 × (the resident memory of this process before any run is built + the
//!   largest prepared simulation + its records: 256 B per curve row and 24 B per particle
//!   per kept strain snapshot), rounded up to 64 MiB, at least 256 MiB.
//!
//! The script asks Slurm for SIGTERM 120 s before the time limit (`--signal=B:TERM@120`):
//! the sweep forwards it to its run, which writes its checkpoint, so resubmitting the script
//! continues every unfinished run.

use super::{Plan, SweepArgs};
use crate::cost::{measure, resident_bytes};
use crate::run::prepare;
use crate::scene::LoadedScene;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Default CPUs per array task.
pub const DEFAULT_CPUS: usize = 4;

/// The resources of one array task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resources {
    /// `--cpus-per-task`.
    pub cpus: usize,
    /// `--mem` (MiB).
    pub mem_mib: u64,
    /// `--time` (s).
    pub time_s: u64,
}

/// Resources from the costliest run's estimate: its setup and loop time (s) and the memory
/// it holds (bytes; see the module docs).
pub fn resources(cpus: usize, setup_s: f64, loop_s: f64, bytes: u64) -> Resources {
    let time = (2.0 * (setup_s + loop_s) + 300.0).max(600.0);
    let mib = (1.5 * bytes as f64 / (1u64 << 20) as f64).max(256.0);
    Resources {
        cpus,
        mem_mib: (mib / 64.0).ceil() as u64 * 64,
        time_s: (time / 60.0).ceil() as u64 * 60,
    }
}

/// `D-HH:MM:SS`, Slurm's time format.
pub fn slurm_time(s: u64) -> String {
    let (d, h, m, x) = (s / 86400, s / 3600 % 24, s / 60 % 60, s % 60);
    format!("{d}-{h:02}:{m:02}:{x:02}")
}

/// A word quoted for the POSIX shell.
fn sh(p: impl AsRef<std::ffi::OsStr>) -> String {
    let s = p.as_ref().to_string_lossy();
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn absolute(p: &Path) -> Result<PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// Estimates every run, writes `DIR/sweep.sbatch` (and `DIR/logs/` for the task logs) and
/// returns the script's path. `plan.dir` is absolute.
pub fn emit(plan: Plan, dir: &Path, args: &SweepArgs) -> Result<PathBuf, String> {
    let n = plan.tasks.len();
    let cpus = args.threads.unwrap_or(DEFAULT_CPUS);
    let here = cpus.min(crate::runner::cores());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(here)
        .stack_size(64 << 20)
        .build()
        .map_err(|e| format!("cannot start the thread pool: {e}"))?;
    let base = resident_bytes().unwrap_or(0);
    let (mut worst_time, mut worst_bytes, mut worst) = (0.0f64, 0u64, String::new());
    let mut lines = Vec::new();
    for t in &plan.tasks {
        let loaded = LoadedScene {
            scene: t.scene.clone(),
            path: plan.scene_file(t),
            base_dir: PathBuf::from("."),
            text: String::new(),
            warnings: Vec::new(),
        };
        let (c, setup_s) = pool.install(|| -> Result<_, String> {
            let mut sim = prepare(&loaded).map_err(|e| format!("{}: {e}", t.folder))?;
            let c = measure(&mut sim, &t.scene);
            Ok((c, sim.setup_s))
        })?;
        let steps = c.expected_steps();
        let o = &t.scene.output;
        let records = steps / o.curve_every.max(1) * 256
            + o.strain_every
                .map_or(0, |k| steps / k.max(1) * c.particles as u64 * 24);
        let bytes = c.resident_bytes.unwrap_or(base).saturating_sub(base) + records;
        let time = setup_s + c.loop_s();
        lines.push(format!(
            "#   {}: {} particles, {} steps × {:.3e} s + {:.1} s setup, {:.0} MB",
            t.folder,
            c.particles,
            steps,
            c.step_s,
            setup_s,
            bytes as f64 / 1e6
        ));
        if time > worst_time {
            worst_time = time;
            worst = t.folder.clone();
        }
        worst_bytes = worst_bytes.max(bytes);
    }
    let r = resources(cpus, 0.0, worst_time, base + worst_bytes);
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| format!("{}: {e}", dir.join("logs").display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the saxum binary: {e}"))?;
    let study = absolute(&plan.study.path)?;
    let logs = absolute(&dir.join("logs"))?;
    let s = &plan.study.study;
    let mut t = String::new();
    let _ = writeln!(t, "#!/bin/bash");
    let _ = writeln!(
        t,
        "# saxum sweep `{}`: {n} runs, one per array task (written by `saxum sweep {} \
         --emit-slurm {}`).",
        s.name,
        plan.study.path.display(),
        dir.display()
    );
    let _ = writeln!(
        t,
        "# Resources for the costliest run ({worst}), estimated on this machine with {here} \
         thread(s): --time = 2 × (setup + loop) + 5 min, --mem = 1.5 × the resident estimate."
    );
    for l in &lines {
        let _ = writeln!(t, "{l}");
    }
    let _ = writeln!(t, "#SBATCH --job-name=saxum-{}", s.name);
    let _ = writeln!(t, "#SBATCH --array=0-{}", n.saturating_sub(1));
    let _ = writeln!(t, "#SBATCH --cpus-per-task={}", r.cpus);
    let _ = writeln!(t, "#SBATCH --mem={}M", r.mem_mib);
    let _ = writeln!(t, "#SBATCH --time={}", slurm_time(r.time_s));
    let _ = writeln!(t, "#SBATCH --output={}/%A_%a.out", logs.display());
    let _ = writeln!(t, "#SBATCH --signal=B:TERM@120");
    let _ = writeln!(t, "set -eu");
    let _ = writeln!(t, "SAXUM=\"${{SAXUM:-{}}}\"", exe.display());
    let _ = writeln!(
        t,
        "exec \"$SAXUM\" sweep {} --out {} --variant \"$SLURM_ARRAY_TASK_ID\" --threads \
         \"${{SLURM_CPUS_PER_TASK:-{}}}\" --checkpoint-every {}",
        sh(&study),
        sh(&plan.dir),
        r.cpus,
        sh(&args.checkpoint_every)
    );
    let path = dir.join("sweep.sbatch");
    saxum_core::io::write_atomic(&path, t.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    println!(
        "slurm           {n} array tasks, {} CPUs, {} MiB, {} each (costliest run {worst})",
        r.cpus,
        r.mem_mib,
        slurm_time(r.time_s)
    );
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resources_have_floors_margins_and_slurm_units() {
        let r = resources(4, 1.0, 10.0, 10 << 20);
        assert_eq!(
            r,
            Resources {
                cpus: 4,
                mem_mib: 256,
                time_s: 600
            }
        );
        let r = resources(8, 100.0, 3500.0, 1 << 30);
        assert_eq!(r.mem_mib, 1536);
        assert_eq!(r.time_s, 7500);
        assert_eq!(slurm_time(r.time_s), "0-02:05:00");
        assert_eq!(slurm_time(90061), "1-01:01:01");
        assert_eq!(sh("a'b"), "'a'\\''b'");
    }
}
