//! `saxum calibrate`: fits micro-parameters of a method to macroscopic lab targets (a
//! calibration file, [`saxum_core::scene::calibration`]), by Levenberg–Marquardt on
//! log-parameters ([`solve`]) over child `saxum run` processes.
//!
//! **First step from physics.** The first Jacobian is not measured: it follows from the
//! parameters' laws at the starting point's measured values (d ln Q / d ln p):
//!
//! * `Stiffness` (contact modulus Y): E ∝ Y (1);
//! * `StiffnessRatio` α = k_s/k_n of bonded spheres: ν = (1 − α)/(4 + α) and
//!   E ∝ (2 + 3α)/(4 + α) (random packings, Liao, Chang, Young & Chang 1997), so
//!   dν/d ln α = k·α·(−5/(4 + α)²) with k the measured ν over that formula's ν, and
//!   d ln E/d ln α = α·(3/(2 + 3α) − 1/(4 + α));
//! * `TensileStrength` t: UTS ∝ t (1) in a tension test (direct tension, Brazilian), UCS ∝
//!   √t (½) in compression;
//! * `Cohesion` c: UCS ∝ √c (½) in compression, none in tension (bonds fail in tension
//!   there);
//! * `Poisson` (a continuum ν, GPD `poisson`): the specimen's ν ∝ it, dν/d ln p = ν;
//! * `Criterion` (a parameter of a GPD strength criterion: `method.criterion.sigma_c`, `.m`,
//!   `.b`, ...): a compression test's σ1 (or σ1 − σ3) changes as the scene's own criterion
//!   at the test's σ2, σ3 does, d ln σ1/d ln p from central differences of the criterion
//!   formula ([`envelope::criterion_slopes`]). The homogeneous specimen follows its
//!   criterion (within 1.3% on the lattice cube); Weibull heterogeneity lowers the strength
//!   by a factor that changes little with the confinement, which the first step then
//!   corrects at once.
//!
//! With E ∝ Y, UTS ∝ t, UCS ∝ √(t c) and ν(α) this first step is the classical by-hand
//! recipe (scale Y by E_target/E, t by UTS_target/UTS, c to close the UCS, α from ν) done at
//! once; the later steps correct it with the secants of the runs (Broyden) and, when a step
//! fails, with finite differences (one parallel batch of one run per parameter and test).
//!
//! **Envelopes** ([`envelope`]): the failure points of a strength envelope (lab tests, or a
//! Hoek–Brown or Mohr–Coulomb envelope) become one test each (`p0`, `p1`, ...: the envelope
//! scene at the point's σ3 and σ2) with a σ1 target; their residuals form a group met on
//! its RMS (`solve::Options::groups`). The iterations run the listed `fit` points; at the
//! end the best point runs at every point (`envelope.md|csv`, `figures/envelope.png|svg`,
//! σ1 against σ2 per σ3, lab and simulated), and the calibration is met only when the
//! envelope's RMS over every point is.
//!
//! **Confirmation** (`confirm` in the file): after the search the file's tests run once more
//! at the best parameters with the confirmation's overrides (`specimen.count=10000`), in
//! `DIR/confirm/`; `confirm.md|csv` tabulate every target there beside its value at the best
//! point.
//!
//! **Evaluations and resuming.** Parameter values are rounded to 4 significant digits; an
//! evaluation is the runs of every test at those values, in `DIR/evals/KEY/TEST/` (KEY:
//! `name=value_…`), with the expanded scene `DIR/evals/KEY/TEST.ron` (no VTU, strain
//! snapshots or figures) and log `TEST.log`.
//! A run folder holding a finished run of that scene is kept, an interrupted one resumes
//! from its checkpoint (as `saxum sweep` does), so a killed calibration, run again, follows
//! the same path (the search is deterministic) and runs only what was not finished.
//!
//! **Outputs** (`DIR`, written atomically after every evaluation): `calibration.csv` and
//! `calibration.md` (every evaluation: iteration, kind, parameters, each target's value and
//! error, cost, the runs' wall time), and, at the end, `calibrated/TEST.ron` (each test's
//! scene at the best parameters) and `figures/calibration.png|svg` (every target's value and
//! every parameter against the evaluation number).

pub mod envelope;
pub mod solve;

use crate::results::{curve, load_run, RunOutcome};
use crate::runner::{self, Event, Job};
use crate::scene::{self, Scene};
use crate::sweep::{run_args, run_state, State};
use nalgebra::{DMatrix, DVector};
use saxum_core::io::write_atomic;
use saxum_core::scene::calibration::{
    load_calibration, Calibration, Law, LoadedCalibration, Quantity, Tolerance,
};
use saxum_core::scene::LoadingConfig;
use solve::{Evaluate, Kind};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Command-line arguments of `saxum calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateArgs {
    /// Calibration file (RON): tests, targets, parameters, budget.
    pub calibration: PathBuf,
    /// Calibration folder (default: the file's output.dir, else runs/NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// rayon threads per run (default 1: the runs of an iteration run side by side).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Simulations at a time (default: the file's `jobs`).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Check the file and every test's scene at the starting parameters; run nothing.
    #[arg(long)]
    pub check: bool,
    /// Checkpoint cadence of each run, as for `saxum run`.
    #[arg(long, value_name = "N|TIME", default_value = "10m")]
    pub checkpoint_every: String,
}

/// Values rounded to 4 significant digits (the evaluation key's precision).
fn rounded(x: f64) -> f64 {
    format!("{x:.3e}").parse().unwrap_or(x)
}

/// The folder name of an evaluation: `short=value_…` of the rounded values.
fn key(c: &Calibration, values: &[f64]) -> String {
    c.labels()
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{p}={v:.3e}"))
        .collect::<Vec<_>>()
        .join("_")
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || "._=+-".contains(ch) {
                ch
            } else {
                '_'
            }
        })
        .collect()
}

/// Test `k`'s scene at parameter `values` (its `sets`, then one `--set` per parameter),
/// validated, with an absolute import path and no output folder of its own. Errors name the
/// calibration file's field.
fn test_scene(lc: &LoadedCalibration, k: usize, values: &[f64]) -> Result<Scene, String> {
    let c = &lc.calibration;
    let mut sets = c.tests[k].sets.clone();
    sets.extend(
        c.parameters
            .iter()
            .zip(values)
            .flat_map(|(p, v)| p.sets(*v)),
    );
    let path = &lc.scenes[k];
    let base_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let field = format!("tests[{k}]");
    let l =
        scene::load_with(path, &sets).map_err(|e| lc.error(&field, e.to_string()).to_string())?;
    let file = path.display().to_string();
    scene::check_geometry(&l.scene, &base_dir, "", &file)
        .map_err(|e| lc.error(&field, e.to_string()).to_string())?;
    let mut s = crate::compare::absolute_import(&l.scene, &base_dir);
    s.output.dir = None;
    Ok(s)
}

/// The calibration of the confirmation: the file's tests with the confirmation's overrides
/// after their own sets, the file's targets (None without a confirmation or without tests).
fn confirmation(lc: &LoadedCalibration) -> Option<LoadedCalibration> {
    let conf = lc.calibration.confirm.as_ref()?;
    if lc.calibration.tests.is_empty() {
        return None;
    }
    let mut c = lc.clone();
    for t in &mut c.calibration.tests {
        t.sets.extend(conf.sets.iter().cloned());
    }
    c.calibration.envelope = None;
    Some(c)
}

/// Writes `confirm.csv` and `confirm.md`: each target at the best point on the calibration's
/// tests and on the confirmation's.
fn write_confirm(
    dir: &Path,
    c: &Calibration,
    sets: &[String],
    best: &Row,
    conf: &Row,
) -> Result<Vec<PathBuf>, String> {
    let mut csv = String::from(
        "test,quantity,target,calibrated,calibrated_error,confirmed,confirmed_error\n",
    );
    let mut md = format!(
        "# Confirmation of calibration `{}`\n\nThe best point's tests run again with `{}`.\n\n\
         | test | quantity | target | calibrated (error) | confirmed (error) |\n|---|---|---|---|---|\n",
        c.name,
        sets.join("`, `")
    );
    for (i, t) in c.targets.iter().enumerate() {
        let (a, b) = (best.measured[i], conf.measured[i]);
        let (ea, eb) = (t.tolerance.error(a, t.value), t.tolerance.error(b, t.value));
        let _ = writeln!(
            csv,
            "{},{},{:e},{a:e},{ea:e},{b:e},{eb:e}",
            t.test,
            t.quantity.key(),
            t.value
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} ({}) | {} ({}) |",
            t.test,
            t.quantity.key(),
            show(t.quantity, t.value),
            show(t.quantity, a),
            show_err(t.tolerance, ea),
            show(t.quantity, b),
            show_err(t.tolerance, eb)
        );
    }
    let met = c
        .targets
        .iter()
        .zip(&conf.measured)
        .all(|(t, v)| t.tolerance.error(*v, t.value).abs() <= t.tolerance.value());
    let _ = writeln!(
        md,
        "\nAt the confirmation: {} ({:.0} s of run wall time).",
        if met {
            "every target within its tolerance"
        } else {
            "not every target within its tolerance"
        },
        conf.wall_s
    );
    let files = vec![dir.join("confirm.csv"), dir.join("confirm.md")];
    write_atomic(&files[0], csv.as_bytes()).map_err(|e| format!("{}: {e}", files[0].display()))?;
    write_atomic(&files[1], md.as_bytes()).map_err(|e| format!("{}: {e}", files[1].display()))?;
    Ok(files)
}

/// Whether a scene's test measures a tensile strength (direct tension, Brazilian disc).
fn is_tension(s: &Scene) -> bool {
    matches!(
        s.loading,
        LoadingConfig::DirectTension { .. } | LoadingConfig::Brazilian { .. }
    )
}

/// One evaluation as tabulated.
#[derive(Debug, Clone)]
pub struct Row {
    /// Iteration.
    pub iteration: usize,
    /// What it was for.
    pub kind: Kind,
    /// Parameter values (rounded).
    pub values: Vec<f64>,
    /// Per target, the measured value (NaN when missing).
    pub measured: Vec<f64>,
    /// Cost ½‖r‖².
    pub cost: f64,
    /// Sum of its runs' wall times (s, as their summary.json give them).
    pub wall_s: f64,
    /// Whether it became the best point.
    pub accepted: bool,
}

/// The runs of a calibration: evaluates points as child processes in the calibration folder.
struct Runs<'a> {
    lc: &'a LoadedCalibration,
    dir: PathBuf,
    threads: usize,
    jobs: usize,
    every: String,
    exe: PathBuf,
    /// Every evaluation so far (iteration and acceptance are filled in by the caller).
    rows: Vec<Row>,
    /// Simulations run so far in this process (not kept ones).
    ran: usize,
    /// Whether every evaluation rewrites `calibration.csv|md` (not for the confirmation).
    tables: bool,
}

impl<'a> Runs<'a> {
    /// The search's runs of `lc` in the calibration folder `dir`, `jobs` at a time (every
    /// evaluation rewrites the calibration tables).
    fn new(
        lc: &'a LoadedCalibration,
        dir: &Path,
        args: &CalibrateArgs,
        jobs: usize,
    ) -> Result<Runs<'a>, String> {
        Ok(Runs {
            lc,
            dir: dir.to_path_buf(),
            threads: args.threads,
            jobs,
            every: args.checkpoint_every.clone(),
            exe: runner::saxum_exe()?,
            rows: Vec::new(),
            ran: 0,
            tables: true,
        })
    }

    /// Runs of another calibration `lc` in folder `dir` with this one's settings, which do
    /// not rewrite the calibration tables (the confirmations).
    fn sibling<'b>(&self, lc: &'b LoadedCalibration, dir: PathBuf) -> Runs<'b> {
        Runs {
            lc,
            dir,
            threads: self.threads,
            jobs: self.jobs,
            every: self.every.clone(),
            exe: self.exe.clone(),
            rows: Vec::new(),
            ran: 0,
            tables: false,
        }
    }

    fn eval_dir(&self, values: &[f64]) -> PathBuf {
        self.dir
            .join("evals")
            .join(key(&self.lc.calibration, values))
    }

    /// The measured value of every target from an evaluation's run folders.
    fn measure(&self, values: &[f64]) -> (Vec<f64>, f64) {
        let c = &self.lc.calibration;
        let ed = self.eval_dir(values);
        let mut wall = 0.0;
        let mut per_test = Vec::new();
        for (k, t) in c.tests.iter().enumerate() {
            let dir = ed.join(&t.name);
            let mut warnings = Vec::new();
            let l = load_run(
                &RunOutcome {
                    label: t.name.clone(),
                    dir,
                    status: 0,
                    wall_s: 0.0,
                },
                &mut warnings,
            );
            wall += l.summary["performance"]["wall_s"].as_f64().unwrap_or(0.0);
            // A specimen that fails before its axial loading starts (no loading rows: a
            // true-triaxial specimen weaker than its σ2 target at σ1 = σ2) failed at the
            // highest σ1 it reached, which is at most its σ2 target (a run that diverges
            // after such a failure can report more): that is its σ1 at failure.
            let loading_rows = l.rows.iter().any(|r| r.phase == 1);
            if !loading_rows && !l.rows.is_empty() {
                let cap = test_scene(self.lc, k, values)
                    .ok()
                    .and_then(|s| match s.loading {
                        LoadingConfig::TrueTriaxial { sigma2, .. } => Some(sigma2),
                        _ => None,
                    })
                    .unwrap_or(f64::INFINITY);
                let s1 = l
                    .rows
                    .iter()
                    .map(|r| r.sig[0])
                    .fold(f64::NAN, f64::max)
                    .min(cap);
                println!(
                    "  [{}/{}] failed before the axial loading, at σ1 = {:.1} MPa: its σ1 at \
                     failure",
                    key(c, values),
                    t.name,
                    s1 / 1e6
                );
                per_test.push(Some((f64::NAN, f64::NAN, f64::NAN, s1)));
                continue;
            }
            per_test.push(curve(&l).map(|a| {
                // σ1 at the peak row of the loading rows (compression positive).
                let s1 = l
                    .rows
                    .iter()
                    .filter(|r| r.phase == 1)
                    .nth(a.peak.row)
                    .map_or(f64::NAN, |r| r.sig[0]);
                (a.young_modulus, a.poisson_ratio, a.peak.stress, s1)
            }));
        }
        let measured = c
            .targets
            .iter()
            .map(|tg| {
                let k = c.tests.iter().position(|t| t.name == tg.test).unwrap_or(0);
                per_test[k].map_or(f64::NAN, |(e, nu, peak, s1)| match tg.quantity {
                    Quantity::Young => e,
                    Quantity::Poisson => nu,
                    Quantity::Strength => peak,
                    Quantity::Sigma1 => s1,
                })
            })
            .collect();
        (measured, wall)
    }
}

/// The residual of a target at measured value `v`: w·ln(v/target)/ln(1 + tol) for a
/// relative tolerance (so |r| ≤ w implies |v/target − 1| ≤ tol on both sides, and E ∝ Y is
/// linear in ln Y), w·(v − target)/tol for an absolute one.
fn residual(t: &saxum_core::scene::calibration::Target, v: f64) -> f64 {
    match t.tolerance {
        Tolerance::Relative(tol) => t.weight * (v / t.value).ln() / tol.ln_1p(),
        Tolerance::Absolute(tol) => t.weight * (v - t.value) / tol,
    }
}

/// The measured value of a target from its residual (the inverse of [`residual`]).
fn value_of(t: &saxum_core::scene::calibration::Target, r: f64) -> f64 {
    match t.tolerance {
        Tolerance::Relative(tol) => t.value * (r * tol.ln_1p() / t.weight).exp(),
        Tolerance::Absolute(tol) => t.value + r * tol / t.weight,
    }
}

/// Residuals of measured values (None when one is not finite, e.g. no peak).
fn residuals(c: &Calibration, measured: &[f64]) -> Option<DVector<f64>> {
    let r: Vec<f64> = c
        .targets
        .iter()
        .zip(measured)
        .map(|(t, v)| residual(t, *v))
        .collect();
    r.iter()
        .all(|x| x.is_finite())
        .then(|| DVector::from_vec(r))
}

impl Evaluate for Runs<'_> {
    fn evaluate(
        &mut self,
        zs: &[DVector<f64>],
        kinds: &[Kind],
    ) -> Result<Vec<Option<DVector<f64>>>, String> {
        let c = &self.lc.calibration;
        let points: Vec<Vec<f64>> = zs
            .iter()
            .map(|z| z.iter().map(|x| rounded(x.exp())).collect())
            .collect();
        let mut jobs = Vec::new();
        for values in &points {
            let ed = self.eval_dir(values);
            std::fs::create_dir_all(&ed).map_err(|e| format!("{}: {e}", ed.display()))?;
            for (k, t) in c.tests.iter().enumerate() {
                // An evaluation writes what the targets read; the calibrated scenes keep
                // the test scene's own output settings.
                let mut s = test_scene(self.lc, k, values)?;
                crate::scene::results_only(&mut s);
                let file = ed.join(format!("{}.ron", t.name));
                write_atomic(&file, s.to_ron().as_bytes())
                    .map_err(|e| format!("{}: {e}", file.display()))?;
                let run_dir = ed.join(&t.name);
                let log = ed.join(format!("{}.log", t.name));
                if let Some(pid) = runner::still_running(&log) {
                    return Err(format!(
                        "{}: still being run by process {pid} (of an earlier calibration); \
                         wait for it to end or stop it",
                        run_dir.display()
                    ));
                }
                let st = run_state(&run_dir, &s);
                if st == State::Finished {
                    continue;
                }
                jobs.push(Job {
                    label: format!("{}/{}", key(c, values), t.name),
                    args: run_args(&file, &run_dir, &st, self.threads, &self.every),
                    log,
                });
            }
        }
        if !jobs.is_empty() {
            let n = jobs.len();
            let mut done = 0;
            runner::run_all(&self.exe, &jobs, self.jobs, |ev| match ev {
                Event::Started(_, j) => println!("  [{}] started", j.label),
                Event::Finished(_, j, o) => {
                    done += 1;
                    println!(
                        "  [{}] {} in {:.1} s ({done}/{n})",
                        j.label,
                        if o.status == 0 {
                            "finished".to_string()
                        } else {
                            format!("FAILED (exit {}, log {})", o.status, j.log.display())
                        },
                        o.wall_s
                    );
                }
            })?;
            self.ran += n;
        }
        let mut out = Vec::new();
        for (values, kind) in points.iter().zip(kinds) {
            let (measured, wall_s) = self.measure(values);
            let r = residuals(c, &measured);
            let row = Row {
                iteration: 0,
                kind: *kind,
                values: values.clone(),
                measured,
                cost: solve::cost(&r),
                wall_s,
                accepted: false,
            };
            if self.tables {
                println!("{}", line(c, &row));
            }
            self.rows.push(row);
            out.push(r);
        }
        if self.tables {
            write_tables(&self.dir, c, &self.rows, None)?;
        }
        Ok(out)
    }
}

/// A quantity's value as written (GPa, MPa, or plain for ν).
fn show(q: Quantity, v: f64) -> String {
    match q {
        Quantity::Young => format!("{:.2} GPa", v / 1e9),
        Quantity::Poisson => format!("{v:.3}"),
        Quantity::Strength | Quantity::Sigma1 => format!("{:.2} MPa", v / 1e6),
    }
}

/// A target's error as written: a percentage for a relative tolerance, else absolute.
fn show_err(tol: Tolerance, e: f64) -> String {
    match tol {
        Tolerance::Relative(_) => format!("{:+.1}%", 100.0 * e),
        Tolerance::Absolute(_) => format!("{e:+.3}"),
    }
}

/// The progress line of an evaluation.
fn line(c: &Calibration, r: &Row) -> String {
    let p: Vec<String> = c
        .labels()
        .iter()
        .zip(&r.values)
        .map(|(p, v)| format!("{p}={v:.4e}"))
        .collect();
    let t: Vec<String> = c
        .targets
        .iter()
        .zip(&r.measured)
        .map(|(t, v)| {
            format!(
                "{} {} {} ({})",
                t.test,
                t.quantity.key(),
                show(t.quantity, *v),
                show_err(t.tolerance, t.tolerance.error(*v, t.value))
            )
        })
        .collect();
    format!(
        "{:<14} {}  ->  {}",
        r.kind.label(),
        p.join(" "),
        t.join(", ")
    )
}

/// Files written by [`write_tables`].
struct Written {
    csv: PathBuf,
    md: PathBuf,
}

/// Writes `calibration.csv` and `calibration.md` of the rows (with the end of the search
/// when it ended).
fn write_tables(
    dir: &Path,
    c: &Calibration,
    rows: &[Row],
    end: Option<(&str, usize)>,
) -> Result<Written, String> {
    let mut csv = String::from("evaluation,iteration,kind,accepted");
    for p in c.labels() {
        let _ = write!(csv, ",{p}");
    }
    for t in &c.targets {
        let _ = write!(csv, ",{0}_{1},{0}_{1}_error", t.test, t.quantity.key());
    }
    csv.push_str(",cost,wall_s\n");
    let mut md = format!("# Calibration `{}`\n\n", c.name);
    if !c.description.is_empty() {
        let _ = writeln!(md, "{}\n", c.description);
    }
    md.push_str("Targets: ");
    let tg: Vec<String> = c
        .targets
        .iter()
        .map(|t| {
            format!(
                "{} {} = {} (±{})",
                t.test,
                t.quantity.key(),
                show(t.quantity, t.value),
                match t.tolerance {
                    Tolerance::Relative(x) => format!("{:.1}%", 100.0 * x),
                    Tolerance::Absolute(x) => format!("{x}"),
                }
            )
        })
        .collect();
    let _ = writeln!(md, "{}.\n", tg.join("; "));
    md.push_str("| # | it. | kind | best |");
    for p in c.labels() {
        let _ = write!(md, " {p} |");
    }
    for t in &c.targets {
        let _ = write!(md, " {} {} (error) |", t.test, t.quantity.key());
    }
    md.push_str(" cost | wall (s) |\n|");
    for _ in 0..(4 + c.parameters.len() + c.targets.len() + 2) {
        md.push_str("---|");
    }
    md.push('\n');
    for (i, r) in rows.iter().enumerate() {
        let _ = write!(
            csv,
            "{i},{},{},{}",
            r.iteration,
            r.kind.label(),
            r.accepted as u8
        );
        let _ = write!(
            md,
            "| {i} | {} | {} | {} |",
            r.iteration,
            r.kind.label(),
            if r.accepted { "✓" } else { "" }
        );
        for v in &r.values {
            let _ = write!(csv, ",{v:e}");
            let _ = write!(md, " {v:.4e} |");
        }
        for (t, v) in c.targets.iter().zip(&r.measured) {
            let e = t.tolerance.error(*v, t.value);
            let _ = write!(csv, ",{v:e},{e:e}");
            let _ = write!(
                md,
                " {} ({}) |",
                show(t.quantity, *v),
                show_err(t.tolerance, e)
            );
        }
        let _ = writeln!(csv, ",{:e},{:.2}", r.cost, r.wall_s);
        let _ = writeln!(md, " {:.3} | {:.1} |", r.cost, r.wall_s);
    }
    let sims = rows.len() * c.tests.len();
    let wall: f64 = rows.iter().map(|r| r.wall_s).sum();
    let _ = writeln!(
        md,
        "\n{} evaluations, {sims} simulations, {wall:.0} s of run wall time in all.",
        rows.len()
    );
    if let Some((end, best)) = end {
        let _ = writeln!(md, "\n**{end}**; best: evaluation {best}.");
    }
    let files = Written {
        csv: dir.join("calibration.csv"),
        md: dir.join("calibration.md"),
    };
    write_atomic(&files.csv, csv.as_bytes())
        .map_err(|e| format!("{}: {e}", files.csv.display()))?;
    write_atomic(&files.md, md.as_bytes()).map_err(|e| format!("{}: {e}", files.md.display()))?;
    Ok(files)
}

/// `DIR/figures/calibration.png|svg`: per target its measured value against the evaluation
/// number with the target as a line, per parameter its value (SI units; E and strengths in
/// GPa and MPa).
fn figure(dir: &Path, c: &Calibration, rows: &[Row]) -> Result<Vec<PathBuf>, String> {
    use saxum_analysis::plot::{sweep_figure, SweepPanel};
    let last = rows.len().saturating_sub(1) as f64;
    let mut panels = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let (unit, scale) = match t.quantity {
            Quantity::Young => ("GPa", 1e-9),
            Quantity::Poisson => ("-", 1.0),
            Quantity::Strength | Quantity::Sigma1 => ("MPa", 1e-6),
        };
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.measured[i].is_finite())
            .map(|(k, r)| (k as f64, r.measured[i] * scale))
            .collect();
        panels.push(SweepPanel {
            metric: format!("{} {} ({unit})", t.test, t.quantity.key()),
            series: vec![
                ("runs".into(), pts),
                (
                    "target".into(),
                    vec![(0.0, t.value * scale), (last, t.value * scale)],
                ),
            ],
        });
    }
    for (j, p) in c.labels().into_iter().enumerate() {
        panels.push(SweepPanel {
            metric: p,
            series: vec![(
                String::new(),
                rows.iter()
                    .enumerate()
                    .map(|(k, r)| (k as f64, r.values[j]))
                    .collect(),
            )],
        });
    }
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| format!("{}: {e}", figs.display()))?;
    sweep_figure(
        &figs.join("calibration"),
        &format!("calibration {}: every evaluation", c.name),
        "evaluation",
        &panels,
    )
    .map_err(|e| e.to_string())
}

/// The physics-based Jacobian d r / d z at a point with residuals `r` (module docs).
fn physics_jacobian(
    c: &Calibration,
    tension: &[bool],
    slopes: &[Vec<(f64, f64)>],
    z: &DVector<f64>,
    r: &DVector<f64>,
) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(c.targets.len(), c.parameters.len());
    for (i, t) in c.targets.iter().enumerate() {
        let v = value_of(t, r[i]);
        let k = c.tests.iter().position(|x| x.name == t.test).unwrap_or(0);
        for (jj, p) in c.parameters.iter().enumerate() {
            let a = z[jj].exp();
            // d ln Q / d ln p (for ν: dν / d ln p).
            let s = match (p.law, t.quantity) {
                (Law::Stiffness, Quantity::Young) => 1.0,
                (Law::StiffnessRatio, Quantity::Young) => {
                    a * (3.0 / (2.0 + 3.0 * a) - 1.0 / (4.0 + a))
                }
                (Law::StiffnessRatio, Quantity::Poisson) => {
                    let model = (1.0 - a) / (4.0 + a);
                    let scale = if v.is_finite() && v > 0.0 && model > 0.0 {
                        v / model
                    } else {
                        1.0
                    };
                    scale * a * (-5.0 / (4.0 + a).powi(2))
                }
                (Law::TensileStrength, Quantity::Strength) if tension[k] => 1.0,
                (Law::TensileStrength, Quantity::Strength) => 0.5,
                (Law::Cohesion, Quantity::Strength) if !tension[k] => 0.5,
                (Law::Poisson, Quantity::Poisson) if v.is_finite() => v,
                (Law::Criterion, Quantity::Sigma1) => slopes[k][jj].0,
                (Law::Criterion, Quantity::Strength) if !tension[k] => slopes[k][jj].1,
                _ => 0.0,
            };
            // d r / d z from d ln Q / d ln p (dν / d ln p for ν) and the residual's form.
            let dq = match (t.tolerance, t.quantity) {
                (Tolerance::Relative(tol), Quantity::Poisson) => s / v / tol.ln_1p(),
                (Tolerance::Relative(tol), _) => s / tol.ln_1p(),
                (Tolerance::Absolute(tol), Quantity::Poisson) => s / tol,
                (Tolerance::Absolute(tol), _) => s * v / tol,
            };
            j[(i, jj)] = t.weight * dq;
        }
    }
    j
}

/// Builds every test's scene with its own `sets` (an error is located at `tests[k]`), with
/// each parameter alone at its start, min and max (at `parameters[j]`), and with all at the
/// start and at both corners of the box; returns per test whether it measures a tensile
/// strength.
fn check_scenes(
    lc: &LoadedCalibration,
    start: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Result<Vec<bool>, String> {
    let c = &lc.calibration;
    let mut tension = Vec::new();
    for (k, t) in c.tests.iter().enumerate() {
        let path = &lc.scenes[k];
        let own = scene::load_with(path, &t.sets).map_err(|e| {
            lc.error(&format!("tests[{k}]"), format!("test {:?}: {e}", t.name))
                .to_string()
        })?;
        tension.push(is_tension(&own.scene));
        for (j, p) in c.parameters.iter().enumerate() {
            for (what, v) in [("start", p.start), ("min", p.min), ("max", p.max)] {
                let mut sets = t.sets.clone();
                sets.extend(p.sets(v));
                scene::load_with(path, &sets).map_err(|e| {
                    lc.error(
                        &format!(
                            "parameters[{j}].{}",
                            if what == "start" { "path" } else { what }
                        ),
                        format!(
                            "`{}` = {v:e} ({what}) in test {:?}: {e}",
                            p.path.trim(),
                            t.name
                        ),
                    )
                    .to_string()
                })?;
            }
        }
        test_scene(lc, k, start)?;
        for (name, corner) in [("min", lo), ("max", hi)] {
            test_scene(lc, k, corner)
                .map_err(|e| format!("{e} (with every parameter at its {name})"))?;
        }
    }
    Ok(tension)
}

/// The envelope at the best point `best`, at every point (the fitted points' runs are kept),
/// with the runs of `search` (its folder and settings): writes the envelope report and
/// returns its files and whether its RMS meets `rms`.
fn confirm_envelope(
    x: &envelope::Expanded,
    file_lc: &LoadedCalibration,
    rms: f64,
    search: &mut Runs,
    best: &Row,
) -> Result<(Vec<PathBuf>, bool), String> {
    println!(
        "confirm         the best point at all {} envelope points",
        x.all.calibration.tests.len()
    );
    let mut conf = search.sibling(&x.all, search.dir.clone());
    conf.evaluate(&[ln_of(&best.values)], &[Kind::Confirm])?;
    search.ran += conf.ran;
    let rep = envelope::Report::new(&file_lc.envelope_points, &conf.rows[0].measured);
    let files = envelope::write(&search.dir, &file_lc.calibration.name, &x.fitted, rms, &rep)?;
    let met = rep.met(rms);
    println!(
        "envelope        RMS error {:.1}% of σ1 ({:.1} MPa) over {} points{}: {}",
        100.0 * rep.rms_relative,
        rep.rms_abs / 1e6,
        rep.points.len() - rep.missing,
        if rep.missing > 0 {
            format!(" ({} without a peak)", rep.missing)
        } else {
            String::new()
        },
        if met { "met" } else { "not met" }
    );
    Ok((files, met))
}

/// The confirmation `cf` ([`confirmation`]) of the best point `best`, in `DIR/confirm/`:
/// writes `confirm.md|csv` and returns their files.
fn confirm_size(
    cf: &LoadedCalibration,
    search: &mut Runs,
    best: &Row,
) -> Result<Vec<PathBuf>, String> {
    let sets = cf
        .calibration
        .confirm
        .as_ref()
        .map_or(Vec::new(), |c| c.sets.clone());
    println!(
        "confirm         the best point's tests with {}",
        sets.join(", ")
    );
    let mut conf = search.sibling(cf, search.dir.join("confirm"));
    conf.evaluate(&[ln_of(&best.values)], &[Kind::Confirm])?;
    search.ran += conf.ran;
    let row = &conf.rows[0];
    println!("confirmed       {}", line(&cf.calibration, row));
    // The file's targets come first in the search's, in the same order.
    let mut small = best.clone();
    small.measured.truncate(cf.calibration.targets.len());
    write_confirm(&search.dir, &cf.calibration, &sets, &small, row)
}

/// ln of every value.
fn ln_of(v: &[f64]) -> DVector<f64> {
    DVector::from_iterator(v.len(), v.iter().map(|x| x.ln()))
}

/// `saxum calibrate` (see [`CalibrateArgs`] and the module docs).
pub fn main(args: &CalibrateArgs) -> Result<(), String> {
    if args.threads == 0 || args.jobs == Some(0) {
        return Err("--threads and --jobs must be >= 1".into());
    }
    args.checkpoint_every
        .parse::<crate::checkpoint::CheckpointEvery>()
        .map_err(|e| format!("--checkpoint-every: {e}"))?;
    let file_lc = load_calibration(&args.calibration).map_err(|e| e.to_string())?;
    let ex = envelope::expand(&file_lc)?;
    let lc = ex.as_ref().map_or(&file_lc, |x| &x.fit);
    let c = &lc.calibration;
    let start: Vec<f64> = c.parameters.iter().map(|p| rounded(p.start)).collect();
    let lo: Vec<f64> = c.parameters.iter().map(|p| p.min).collect();
    let hi: Vec<f64> = c.parameters.iter().map(|p| p.max).collect();
    let tension = check_scenes(lc, &start, &lo, &hi)?;
    if let Some(x) = &ex {
        check_scenes(&x.all, &start, &lo, &hi)?;
    }
    let confirm = confirmation(&file_lc);
    if let Some(cf) = &confirm {
        for k in 0..cf.calibration.tests.len() {
            test_scene(cf, k, &start)
                .map_err(|e| format!("{e} (with the confirmation's overrides)"))?;
        }
    }
    let dir = c.output_dir(args.out.as_deref());
    if args.check {
        let env = match &ex {
            Some(x) => format!(
                ", envelope of {} points ({} fitted)",
                x.all.calibration.tests.len(),
                x.group.len()
            ),
            None => String::new(),
        };
        println!(
            "{}: ok ({} tests, {} targets, {} parameters{env}, budget {} simulations = {} \
             evaluations) -> {}",
            args.calibration.display(),
            c.tests.len(),
            c.targets.len(),
            c.parameters.len(),
            c.budget,
            c.budget / c.tests.len(),
            dir.display()
        );
        return Ok(());
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let jobs = args.jobs.unwrap_or(c.jobs);
    println!(
        "calibration     {} ({} parameters, {} targets, {} tests; budget {} simulations, {jobs} \
         at a time, {} thread(s) each) -> {}",
        c.name,
        c.parameters.len(),
        c.targets.len(),
        c.tests.len(),
        c.budget,
        args.threads,
        dir.display()
    );
    let mut runs = Runs::new(lc, &dir, args, jobs)?;
    let opts = solve::Options {
        max_evaluations: c.budget / c.tests.len(),
        fd_step: c.fd_step,
        lo: ln_of(&lo),
        hi: ln_of(&hi),
        weights: DVector::from_iterator(c.targets.len(), c.targets.iter().map(|t| t.weight)),
        groups: ex.iter().map(|x| x.group.clone()).collect(),
    };
    let out = solve::minimise(
        &mut runs,
        ln_of(&start),
        |z, r| {
            let values: Vec<f64> = z.iter().map(|x| x.exp()).collect();
            let slopes =
                envelope::criterion_slopes(c.tests.len(), &values, |k, v| test_scene(lc, k, v));
            physics_jacobian(c, &tension, &slopes, z, r)
        },
        &opts,
    )?;
    let mut rows = std::mem::take(&mut runs.rows);
    for (row, rec) in rows.iter_mut().zip(&out.records) {
        row.iteration = rec.iteration;
        row.accepted = rec.accepted;
    }
    let mut end = match out.end {
        solve::End::Converged => "every target met",
        solve::End::Budget => "budget spent before every target was met",
        solve::End::Stalled => "stalled: no step lowers the cost (a target may be out of reach)",
    };
    let best = rows[out.best].clone();
    let mut envelope_files = Vec::new();
    let mut envelope_met = true;
    if let (Some(x), Some(e)) = (&ex, &file_lc.calibration.envelope) {
        let (files, met) = confirm_envelope(x, &file_lc, e.rms, &mut runs, &best)?;
        (envelope_files, envelope_met) = (files, met);
        if out.end == solve::End::Converged && !envelope_met {
            end = "the fitted points met, the envelope at every point not";
        }
    }
    let confirm_files = match &confirm {
        Some(cf) => confirm_size(cf, &mut runs, &best)?,
        None => Vec::new(),
    };
    let w = write_tables(&dir, c, &rows, Some((end, out.best)))?;
    let figures = match figure(&dir, c, &rows) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("warning: no calibration figure: {e}");
            Vec::new()
        }
    };
    let cal = dir.join("calibrated");
    std::fs::create_dir_all(&cal).map_err(|e| format!("{}: {e}", cal.display()))?;
    for (k, t) in file_lc.calibration.tests.iter().enumerate() {
        let s = test_scene(&file_lc, k, &best.values)?;
        let f = cal.join(format!("{}.ron", t.name));
        write_atomic(&f, s.to_ron().as_bytes()).map_err(|e| format!("{}: {e}", f.display()))?;
    }
    if let Some(x) = &ex {
        // The envelope's scene at the best parameters, without a point's stresses.
        let s = test_scene(&x.scene, 0, &best.values)?;
        let f = cal.join("envelope.ron");
        write_atomic(&f, s.to_ron().as_bytes()).map_err(|e| format!("{}: {e}", f.display()))?;
    }
    println!(
        "end             {end} after {} evaluations ({} simulations, {} run now)",
        rows.len(),
        rows.len() * c.tests.len(),
        runs.ran
    );
    println!("best            {}", line(c, &best));
    println!("table           {}, {}", w.csv.display(), w.md.display());
    println!("scenes          {}", cal.display());
    for f in figures.iter().chain(&envelope_files).chain(&confirm_files) {
        println!("output          {}", f.display());
    }
    if out.end == solve::End::Converged && envelope_met {
        Ok(())
    } else {
        Err(format!(
            "{}: {end}; the best point is in {}",
            args.calibration.display(),
            cal.display()
        ))
    }
}
