//! The `saxum` command line: `run`, `check`, `info` and `report`.

use clap::{Parser, Subcommand};
use saxum::run::{prepare, run_scene, RunOptions};
use saxum::scene;
use saxum_core::scene::MethodSpec;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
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
        /// Output folder (default: the scene's output.dir, else runs/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene value: --set method.young=17e9 (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// rayon threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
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

/// Runs `f` on a worker of a thread pool of `n` threads (default: `RAYON_NUM_THREADS` or
/// one per core). Running the whole job inside the pool, rather than calling into it from
/// the main thread, saves a cross-thread hand-off (a futex wake and sleep, microseconds) on
/// every parallel loop of every step.
fn in_pool<T: Send>(
    n: Option<usize>,
    f: impl FnOnce() -> Result<T, String> + Send,
) -> Result<T, String> {
    let mut b = rayon::ThreadPoolBuilder::new().stack_size(64 << 20);
    if let Some(n) = n {
        if n == 0 {
            return Err("--threads must be >= 1".into());
        }
        b = b.num_threads(n);
    }
    let pool = b.build().map_err(|e| e.to_string())?;
    pool.install(f)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A SAXUM_SIMD that names no path, or one this CPU lacks, is refused before any work.
    if let Err(e) = saxum_core::simd::requested() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.cmd {
        Cmd::Run {
            scene,
            out,
            sets,
            threads: t,
        } => in_pool(t, || {
            let loaded = scene::load_with(&scene, &sets).map_err(|e| e.to_string())?;
            let opts = RunOptions {
                out,
                progress: true,
                verbose: true,
            };
            run_scene(&loaded, &opts).and_then(|r| failed_run(&scene, &r))
        }),
        Cmd::Check { scenes, sets } => {
            let mut bad = 0;
            for s in &scenes {
                match scene::load_with(s, &sets) {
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
        } => in_pool(t, || info(&scene, &sets)),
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
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A run that stopped because it failed (non-finite state, a stress-path stage that never
/// settled) is an error of the command, after its outputs are written.
fn failed_run(scene: &Path, r: &saxum::run::RunResult) -> Result<(), String> {
    use saxum::run::StopReason;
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
    let loaded = scene::load_with(path, sets).map_err(|e| e.to_string())?;
    let s = &loaded.scene;
    let sp = saxum_core::specimen::generate(&s.specimen, s.seed, &loaded.base_dir)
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

fn info(path: &Path, sets: &[String]) -> Result<(), String> {
    let loaded = scene::load_with(path, sets).map_err(|e| e.to_string())?;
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
    println!("particles       {}", sp.len());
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
    // Time a short burst of real steps to estimate the run time.
    let burst = 50;
    let t1 = Instant::now();
    for _ in 0..burst {
        let dt = sim.solver.stable_dt();
        saxum::run::advance(&mut sim, dt);
    }
    let per_step = t1.elapsed().as_secs_f64() / burst as f64;
    let est_steps = estimate_steps(s, dt, &sim);
    println!(
        "step cost       {:.3e} s ({:.2e} particle-steps/s, {} threads)",
        per_step,
        sp.len() as f64 / per_step,
        rayon::current_num_threads()
    );
    match est_steps {
        Some(n) => println!(
            "estimated       {} steps, {:.0} s of loop time (to the strain or step limit)",
            n,
            n as f64 * per_step
        ),
        None => println!(
            "estimated       up to {} steps (max_steps), {:.0} s",
            s.stop.max_steps,
            s.stop.max_steps as f64 * per_step
        ),
    }
    Ok(())
}

/// Steps to reach `stop.max_strain` at the loading rate (capped by max_steps).
fn estimate_steps(s: &scene::Scene, dt: f64, sim: &saxum::run::Simulation) -> Option<u64> {
    use scene::{LoadingConfig as L, Rate};
    let max_strain = s.stop.max_strain?;
    let (lo, hi) = (sim.specimen.bbox_min, sim.specimen.bbox_max);
    let (rate, axis) = match &s.loading {
        L::Uniaxial { rate, axis, .. } | L::Triaxial { rate, axis, .. } => (*rate, axis.index()),
        L::TrueTriaxial { rate, axis1, .. } => (*rate, axis1.index()),
        L::DirectTension { rate, axis, .. } => (*rate, axis.index()),
        L::Brazilian { rate, axis, .. } => (*rate, axis.index()),
        _ => return None,
    };
    let len = hi[axis] - lo[axis];
    let strain_rate = match rate {
        Rate::Velocity(v) => 2.0 * v / len,
        Rate::StrainRate(e) => e,
    };
    let n = (max_strain / strain_rate / dt).ceil() as u64;
    Some(n.min(s.stop.max_steps))
}
