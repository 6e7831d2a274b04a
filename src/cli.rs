//! The `saxum` command line: `run`, `resume`, `compare`, `sweep`, `calibrate`, `check`, `info`, `export`,
//! `report` and `fit` ([`main_from`]; the `saxum` binary and the Python package's `saxum`
//! command call it).

use crate::checkpoint::CheckpointEvery;
use crate::pool::in_pool;
use crate::run::{prepare, run_scene, RunOptions};
use crate::scene;
use clap::{Parser, Subcommand};
use saxum_core::scene::MethodSpec;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "saxum",
    version,
    about = "Bonded DEM and GPD simulations of rock specimens"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene to its stop rule and write the run folder.
    Run {
        /// Scene file (RON).
        scene: PathBuf,
        /// Output folder (default: the scene's output.dir, else runs/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene value: --set method.young=17e9 (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// rayon threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Run on the particles of this file instead of generating the scene's specimen
        /// (`x y z r`, as `saxum compare` writes it: its `# saxum-specimen` lines keep the
        /// shape and lattice spacing; it must match the scene's specimen).
        #[arg(long, value_name = "FILE")]
        specimen: Option<PathBuf>,
        /// Write RUN/checkpoint.bin every N steps (5000) or wall time (30s, 10m, 2h); 0: only
        /// on SIGINT/SIGTERM. Resume with `saxum resume RUN`.
        #[arg(long, value_name = "N|TIME", default_value = "10m")]
        checkpoint_every: CheckpointEvery,
        /// Replace an earlier run in the output folder: the files Saxum writes there
        /// (curve.csv, cracks.csv, summary.json, scene.ron, report.md, analysis.json, vtu/
        /// frames, figures) are removed first; other files are kept.
        #[arg(long)]
        overwrite: bool,
    },
    /// Continue an interrupted run from RUN/checkpoint.bin (scene from RUN/scene.ron): the
    /// outputs are byte-identical to those of the run never stopped.
    Resume {
        /// Run folder.
        dir: PathBuf,
        /// rayon threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// As for `run`.
        #[arg(long, value_name = "N|TIME", default_value = "10m")]
        checkpoint_every: CheckpointEvery,
    },
    /// Run one specimen under two or more methods and write a side-by-side report: a compare
    /// file (one specimen, one loading, method blocks), or two or more scene files that share
    /// seed, specimen, material, loading and stop.
    Compare {
        /// A compare file, or two or more scene files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output folder (default: the file's output.dir, else runs/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a value: a shared field (`loading.sigma2=40e6`) or one method block's
        /// (`gpd.method.young=20e9`) of a compare file; every scene's field for scene files.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// rayon threads per run (default: the cores shared among the runs).
        #[arg(long)]
        threads: Option<usize>,
        /// Runs at a time (default: as many as the cores allow).
        #[arg(long)]
        jobs: Option<usize>,
        /// Replace an earlier comparison in the output folder.
        /// Replace an earlier comparison in the output folder.
        #[arg(long)]
        overwrite: bool,
    },
    /// Run the variants of a study file (a base scene or compare file and axes of `--set`
    /// overrides or effect lists), resumably, and tabulate them: DIR/study.csv, study.md and
    /// figures; or write a Slurm job-array script for them (--emit-slurm), or only the table
    /// (--collect).
    Sweep(crate::sweep::SweepArgs),
    /// Fit micro-parameters to macroscopic lab targets (E, ν, UCS, UTS) by
    /// Levenberg–Marquardt over runs of one or more base scenes, resumably: DIR/calibration.csv,
    /// calibration.md and calibrated/TEST.ron.
    Calibrate(crate::calibrate::CalibrateArgs),
    /// Validate a scene file without running it.
    Check {
        /// Scene files.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// Override a scene value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// Build the specimen and solver of a scene and print sizes, dt and cost estimates.
    Info {
        /// Scene file.
        scene: PathBuf,
        /// Override a scene value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// rayon threads.
        #[arg(long)]
        threads: Option<usize>,
        /// Also run the scene to its stop rule on a specimen of 1/8 of the particles and
        /// estimate the steps from its simulated time (costs a few per cent of the run).
        #[arg(long)]
        pilot: bool,
    },
    /// Write the specimen of a scene (as a run would build it) as an `x y z r` file (one sphere
    /// per line, metres): the packing for another code, e.g. Yade (`validation/yade/`).
    Export {
        /// Scene file.
        scene: PathBuf,
        /// Output file (written atomically).
        out: PathBuf,
        /// Override a scene value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// rayon threads (default: all cores). The packing does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Rebuild the figures and the markdown report of a finished run folder.
    Report {
        /// Run folder.
        dir: PathBuf,
    },
    /// Fit strength envelopes (nonlinear and linear unified, Hoek-Brown, Mohr-Coulomb) to
    /// failure data: a CSV of sigma3, sigma2, sigma1 in MPa (compression positive), or a set of
    /// finished run folders (the peak row of each curve.csv gives one point).
    Fit {
        /// One CSV file (`#` comments and a header line allowed), or run folders.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
}

/// Runs the command line `args` (the program name first, as `std::env::args_os` gives them)
/// and returns the process exit status: 0, 1 for an error, 128 + the signal number for a run
/// stopped by SIGINT or SIGTERM. Prints usage and exits the process for `--help`, `--version`
/// and arguments that do not parse (clap).
pub fn main_from<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    // A SAXUM_SIMD that names no path, or one this CPU lacks, is refused before any work.
    if let Err(e) = saxum_core::simd::requested() {
        eprintln!("error: {e}");
        return 1;
    }
    if matches!(cli.cmd, Cmd::Run { .. } | Cmd::Resume { .. }) {
        if let Err(e) = crate::checkpoint::install_signal_handlers() {
            eprintln!("error: {e}");
            return 1;
        }
    }
    let result = match cli.cmd {
        Cmd::Run {
            scene,
            out,
            sets,
            threads: t,
            specimen,
            checkpoint_every,
            overwrite,
        } => in_pool(t, || {
            let loaded = load(&scene, &sets)?;
            let specimen = match specimen {
                Some(f) => {
                    let sp = crate::compare::read_specimen(&f)?;
                    crate::compare::check_specimen(&loaded.scene.specimen, &sp, &f)?;
                    Some(sp)
                }
                None => None,
            };
            let opts = RunOptions {
                out,
                progress: true,
                verbose: true,
                specimen,
                checkpoint_every,
                overwrite,
                ..Default::default()
            };
            run_scene(&loaded, &opts).and_then(|r| failed_run(&scene, &r))
        }),
        Cmd::Compare {
            inputs,
            out,
            sets,
            threads,
            jobs,
            overwrite,
        } => compare(&inputs, out, &sets, threads, jobs, overwrite),
        Cmd::Resume {
            dir,
            threads: t,
            checkpoint_every,
        } => in_pool(t, || {
            let opts = RunOptions {
                progress: true,
                verbose: true,
                checkpoint_every,
                ..Default::default()
            };
            crate::checkpoint::resume(&dir, &opts)
                .and_then(|r| failed_run(&dir.join("scene.ron"), &r))
        }),
        Cmd::Sweep(args) => crate::sweep::main(&args),
        Cmd::Calibrate(args) => crate::calibrate::main(&args),
        Cmd::Check { scenes, sets } => {
            let mut bad = 0;
            for s in &scenes {
                match load(s, &sets) {
                    Ok(l) => println!(
                        "{}: ok ({}, {}, {} effects)",
                        s.display(),
                        l.scene.method.name(),
                        l.scene.loading.name(),
                        l.scene.effects.len()
                    ),
                    Err(e) => {
                        eprintln!("{e}");
                        bad += 1;
                    }
                }
            }
            if bad > 0 {
                Err(format!("{bad} of {} scene(s) invalid", scenes.len()))
            } else {
                Ok(())
            }
        }
        Cmd::Info {
            scene,
            sets,
            threads: t,
            pilot,
        } => in_pool(t, || info(&scene, &sets, pilot)),
        Cmd::Export {
            scene,
            out,
            sets,
            threads: t,
        } => in_pool(t, || export(&scene, &out, &sets)),
        Cmd::Report { dir } => saxum_analysis::report::report(&dir)
            .map(|r| {
                for w in &r.warnings {
                    eprintln!("warning: {w}");
                }
                println!(
                    "wrote {} and {} figures",
                    r.report_md.display(),
                    r.figures.len()
                );
            })
            .map_err(|e| format!("{}: {e}", dir.display())),
        Cmd::Fit { inputs } => fit(&inputs),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            // Killed by a signal, as the shells report it: 128 + the signal number.
            match crate::checkpoint::pending_signal().or_else(crate::runner::stopped_signal) {
                Some(sig) => (128 + sig).clamp(1, 255) as u8,
                None => 1,
            }
        }
    }
}

fn compare(
    inputs: &[PathBuf],
    out: Option<PathBuf>,
    sets: &[String],
    threads: Option<usize>,
    jobs: Option<usize>,
    overwrite: bool,
) -> Result<(), String> {
    use crate::compare::{plan_from_file, plan_from_scenes, run_compare, CompareOptions};
    let plan = if inputs.len() == 1 {
        plan_from_file(&inputs[0], sets)?
    } else {
        plan_from_scenes(inputs, sets)?
    };
    if threads == Some(0) || jobs == Some(0) {
        return Err("--threads and --jobs must be >= 1".into());
    }
    let opts = CompareOptions {
        out,
        threads,
        jobs,
        overwrite,
        verbose: true,
    };
    let r = in_pool(None, || run_compare(&plan, &opts))?;
    println!("comparison      {}", r.report.display());
    Ok(())
}

/// Loads a scene (with `--set` overrides) and prints its plausibility warnings to stderr.
fn load(path: &Path, sets: &[String]) -> Result<scene::LoadedScene, String> {
    let loaded = scene::load_with(path, sets).map_err(|e| e.to_string())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(loaded)
}

/// A run that stopped because it failed (non-finite state, a stress-path stage that never
/// settled) or was interrupted is an error of the command, after its outputs are written: the
/// message names the scene file, the step and the run folder.
pub fn failed_run(scene: &Path, r: &crate::run::RunResult) -> Result<(), String> {
    use crate::run::StopReason;
    let s = &r.summary;
    match s.stop {
        StopReason::Unstable => Err(format!(
            "{}: the run became unstable at step {} (t = {:.4e} s): the axial stress or strain is              not finite; the rows before it are in {}",
            scene.display(),
            s.steps,
            s.time,
            r.dir.display()
        )),
        StopReason::StageNotReached => Err(format!(
            "{}: a stress-path stage did not settle within servo.max_stage_steps (step {}): the              specimen cannot hold the requested stresses; outputs in {}",
            scene.display(),
            s.steps,
            r.dir.display()
        )),
        StopReason::Interrupted => Err(format!(
            "{}: interrupted at step {} (t = {:.4e} s); the state is in {}, continue with \
             `saxum resume {}`",
            scene.display(),
            s.steps,
            s.time,
            r.dir.join(crate::checkpoint::FILE).display(),
            r.dir.display()
        )),
        StopReason::Diverged => Err(format!(
            "{}: the run diverged: {}; the last state that passed the check is in {} \
             (curve.csv rows, summary.json, the last VTU frame)",
            scene.display(),
            s.guard.as_ref().map_or("a guard failed", |t| t.message.as_str()),
            r.dir.display()
        )),
        _ => Ok(()),
    }
}

/// One failure point per run folder: σ1, σ2, σ3 (MPa) of the peak row of phase 1.
fn run_points(dirs: &[PathBuf]) -> Result<Vec<saxum_analysis::fit::TrueTriaxialPoint>, String> {
    let mut pts = Vec::new();
    for d in dirs {
        let p = d.join("curve.csv");
        let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        let rows =
            saxum_core::record::read_curve(&text).map_err(|e| format!("{}: {e}", p.display()))?;
        let peak = rows
            .iter()
            .filter(|r| r.phase == 1)
            .max_by(|a, b| a.sig[0].total_cmp(&b.sig[0]))
            .ok_or_else(|| format!("{}: no axial-loading rows", p.display()))?;
        let mpa = 1e-6;
        pts.push(saxum_analysis::fit::TrueTriaxialPoint {
            s1: peak.sig[0] * mpa,
            s2: peak.sig[1].max(peak.sig[2]) * mpa,
            s3: peak.sig[1].min(peak.sig[2]) * mpa,
        });
    }
    Ok(pts)
}

fn fit(inputs: &[PathBuf]) -> Result<(), String> {
    let data = if inputs.len() == 1 && inputs[0].is_file() {
        saxum_analysis::fit::read_csv(&inputs[0])
            .map_err(|e| format!("{}: {e}", inputs[0].display()))?
    } else {
        run_points(inputs)?
    };
    for p in &data {
        saxum_analysis::fit::check_point(p)?;
    }
    saxum_analysis::fit::check_points(&data)?;
    let r = saxum_analysis::fit::fit_all(&data);
    println!("{} failure points (MPa, compression positive)", data.len());
    println!("criterion              b      sigma_c (MPa)  m / phi, c       RMS (MPa)");
    let nl = |name: &str, f: &saxum_analysis::fit::NonlinearFit| {
        println!(
            "{name:<22} {:<6.3} {:<14.1} m = {:<12.3} {:.1}",
            f.b, f.sigma_c, f.m, f.rms
        )
    };
    let li = |name: &str, f: &saxum_analysis::fit::LinearFit| {
        // Mohr-Coulomb cohesion from sigma_c and phi: c = sigma_c (1 - sin phi) / (2 cos phi).
        let phi = f.friction_deg.to_radians();
        let c = f.sigma_c * (1.0 - phi.sin()) / (2.0 * phi.cos());
        println!(
            "{name:<22} {:<6.3} {:<14.1} phi = {:.2}, c = {:<6.1} {:.1}",
            f.b, f.sigma_c, f.friction_deg, c, f.rms
        )
    };
    nl("nonlinear unified", &r.nonlinear_unified);
    nl("Hoek-Brown (b = 0)", &r.hoek_brown);
    li("linear unified", &r.linear_unified);
    li("Mohr-Coulomb (b = 0)", &r.mohr_coulomb);
    Ok(())
}

fn export(path: &Path, out: &Path, sets: &[String]) -> Result<(), String> {
    let loaded = load(path, sets)?;
    let s = &loaded.scene;
    let (sp, _) = crate::specimen_cache::specimen_for(&s.specimen, s.seed, &loaded.base_dir)
        .map_err(|e| format!("{}: specimen: {e}", path.display()))?;
    saxum_core::specimen::write_xyzr(out, &sp).map_err(|e| format!("{}: {e}", out.display()))?;
    println!(
        "wrote {} ({} spheres, radii {:.4e} .. {:.4e} m, porosity {:.4})",
        out.display(),
        sp.len(),
        sp.rmin(),
        sp.rmax(),
        sp.porosity()
    );
    Ok(())
}

/// The SIMD path of the hot loops, and how it was chosen.
fn simd_line() -> String {
    use saxum_core::simd::{requested, selected, Level, ENV};
    let how = match requested() {
        Ok(Some(_)) => format!("forced by {ENV}"),
        _ => format!("the best this CPU supports; {ENV}=baseline|avx2|avx512 forces one"),
    };
    let all: Vec<&str> = Level::all_supported().iter().map(|l| l.name()).collect();
    format!("{} ({how}; supported: {})", selected(), all.join(", "))
}

fn info(path: &Path, sets: &[String], pilot: bool) -> Result<(), String> {
    let loaded = load(path, sets)?;
    let s = &loaded.scene;
    let t0 = Instant::now();
    let mut sim = prepare(&loaded)?;
    let setup = t0.elapsed().as_secs_f64();
    let sp = sim.specimen.clone();
    let stats = sim.solver.stats();
    let dt = sim.solver.stable_dt();
    println!("scene           {} ({})", s.name, path.display());
    println!("method          {}", sim.solver.method());
    println!("simd            {}", simd_line());
    println!("loading         {}", sim.controller.describe());
    let fx = sim.solver.active_effects();
    if fx.is_empty() {
        println!("effects         none");
    }
    for (k, e) in fx.iter().enumerate() {
        let head = if k == 0 { "effects" } else { "" };
        println!("{head:<16}{} ({})", e.name, e.placement);
    }
    for (name, value) in sim.solver.settings() {
        println!("{name:<16}{value}");
    }
    println!("particles       {}", sp.len());
    println!("specimen        {}", sim.specimen_origin.describe());
    println!(
        "radii           {:.4e} .. {:.4e} m (ratio {:.3})",
        sp.rmin(),
        sp.rmax(),
        sp.rmax() / sp.rmin()
    );
    println!("porosity        {:.4}", sp.porosity());
    println!(
        "overlap         max {:.3e} m = {:.3}% of Rmin",
        sp.max_overlap(),
        100.0 * sp.max_overlap() / sp.rmin()
    );
    println!(
        "coordination    {:.3} at gamma = 1 (touching), {:.3} at gamma = 1.01 (the final \
         relaxation leaves contacts just open)",
        sp.mean_coordination(1.0),
        sp.mean_coordination(1.01)
    );
    println!(
        "bonds           {} (coordination {:.3})   neighbour pairs {}",
        stats.bonds_initial, stats.coordination, stats.neighbour_pairs
    );
    println!("dt              {dt:.4e} s");
    println!("setup time      {setup:.2} s");
    let c = crate::cost::measure(&mut sim, s);
    println!(
        "step cost       {:.3e} s ({:.2e} particle-steps/s, {} threads)",
        c.step_s,
        sp.len() as f64 / c.step_s,
        c.threads
    );
    match c.steps {
        Some(n) => println!(
            "estimated       {} steps, {:.0} s of loop time (to the strain or step limit)",
            n,
            c.loop_s()
        ),
        None => println!(
            "estimated       up to {} steps (max_steps), {:.0} s",
            s.stop.max_steps,
            c.loop_s()
        ),
    }
    if pilot {
        let p = crate::cost::pilot(&loaded)?;
        let n = p.steps_at(dt, s.stop.max_steps);
        println!(
            "pilot           {} particles, {} steps, {:.4e} s simulated to its stop {:?}, {:.1} s",
            p.particles, p.steps, p.time, p.stop, p.wall_s
        );
        println!(
            "estimated       {} steps, {:.0} s of loop time (from the pilot's simulated time)",
            n,
            n as f64 * c.step_s
        );
    }
    Ok(())
}
