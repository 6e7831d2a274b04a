//! `saxum sweep`: the variants of a study file ([`saxum_core::scene::study`]) run as child
//! `saxum run` processes, resumably, and tabulated.
//!
//! The study folder `DIR` (`--out`, else the study's `output.dir`, else `runs/<name>`) holds
//! one run per variant — and per method block when the base is a compare file:
//!
//! * `scenes/KKKK-….ron` — the run's expanded scene (every override applied);
//! * `variants/KKKK-…/` — its run folder; `logs/KKKK-….log` — its output;
//! * `study.csv`, `study.md` and `figures/sweep_<parameter>.png|svg` ([`table`]).
//!
//! Every scene is built and checked before anything runs; an error names the study file and
//! the axis entry (`axes[0].values[2]`) whose value the base refuses. A run is finished when
//! its `summary.json` exists, it did not stop by a signal, and its `scene.ron` is the
//! variant's scene; a finished run is kept. An interrupted one with a `checkpoint.bin` is
//! continued with `saxum resume`; any other started one is run again (`--overwrite`). So a
//! killed sweep, run again, continues where it stopped.
//!
//! `--variant K` runs run K only (one task of a Slurm job array, [`slurm`]); `--collect`
//! only writes the table, from whatever runs are finished in `DIR`.

pub mod one_at_a_time;
pub mod slurm;
pub mod table;

use crate::checkpoint::CheckpointEvery;
use crate::compare::absolute_import;
use crate::runner::{self, Event, Job};
use crate::scene::{self, EffectConfig, Method, Scene, SceneError, Validator};
use saxum_core::io::write_atomic;
use saxum_core::scene::compare::load_compare;
use saxum_core::scene::study::{load_study, StudyAxis, Variant};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A study file of this build.
pub type Study = saxum_core::scene::study::Study<EffectConfig>;
/// A study file with the file it came from.
pub type LoadedStudy = saxum_core::scene::study::LoadedStudy<EffectConfig>;

/// Command-line arguments of `saxum sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// Study file (RON): a base scene or compare file and axes of overrides.
    pub study: PathBuf,
    /// Study folder (default: the study's output.dir, else runs/NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// rayon threads per run (default: the cores shared among the runs; with
    /// --emit-slurm, the CPUs of each array task, default 4).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Runs at a time (default: as many as the cores allow at --threads each).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only run K (0-based, as numbered in the folder names): one task of a job array.
    #[arg(long, value_name = "K", conflicts_with_all = ["collect", "emit_slurm"])]
    pub variant: Option<usize>,
    /// Write the table from the finished runs in the study folder; run nothing.
    #[arg(long, conflicts_with = "emit_slurm")]
    pub collect: bool,
    /// Write a Slurm job-array script into DIR (one run per array task, resources from the
    /// scenes' cost estimate); run nothing.
    #[arg(long, value_name = "DIR")]
    pub emit_slurm: Option<PathBuf>,
    /// Check the study (every run's scene, as `saxum check`) and list its runs and their
    /// state in the study folder; run nothing.
    #[arg(long, conflicts_with_all = ["collect", "emit_slurm", "variant"])]
    pub check: bool,
    /// Checkpoint cadence of each run, as for `saxum run`.
    #[arg(long, value_name = "N|TIME", default_value = "10m", value_parser = checkpoint_arg)]
    pub checkpoint_every: String,
}

fn checkpoint_arg(s: &str) -> Result<String, String> {
    s.parse::<CheckpointEvery>().map(|_| s.to_string())
}

/// One run of the study: a variant, and a method block of a compare base.
#[derive(Debug, Clone)]
pub struct Task {
    /// Its number: the array index and the folder prefix.
    pub index: usize,
    /// The variant it runs.
    pub variant: Variant<EffectConfig>,
    /// The method block (compare base), else None.
    pub label: Option<String>,
    /// Folder name (`KKKK-…`) under `variants/`, `scenes/` and `logs/`.
    pub folder: String,
    /// The expanded scene.
    pub scene: Scene,
}

/// A study expanded into its runs, every scene checked.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The study file.
    pub study: LoadedStudy,
    /// The runs, in order.
    pub tasks: Vec<Task>,
    /// The study folder.
    pub dir: PathBuf,
}

impl Plan {
    /// The expanded scene file of a run.
    pub fn scene_file(&self, t: &Task) -> PathBuf {
        self.dir.join("scenes").join(format!("{}.ron", t.folder))
    }
    /// The run folder of a run.
    pub fn run_dir(&self, t: &Task) -> PathBuf {
        self.dir.join("variants").join(&t.folder)
    }
    /// The log of a run.
    pub fn log(&self, t: &Task) -> PathBuf {
        self.dir.join("logs").join(format!("{}.log", t.folder))
    }
}

/// The first identifier of RON text (comments and whitespace skipped): `Scene` or `Compare`.
fn first_ident(text: &str) -> &str {
    let mut t = text.strip_prefix('\u{feff}').unwrap_or(text);
    loop {
        t = t.trim_start();
        if let Some(r) = t.strip_prefix("//") {
            t = r.split_once('\n').map_or("", |x| x.1);
        } else if let Some(r) = t.strip_prefix("/*") {
            t = r.split_once("*/").map_or("", |x| x.1);
        } else {
            break;
        }
    }
    let end = t
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(t.len());
    &t[..end]
}

/// The base of a study, read once.
enum Base {
    Scene,
    Compare(Vec<String>),
}

/// The scenes of one variant: (block label, scene) per run, or the error of the base.
fn expand(
    ls: &LoadedStudy,
    base: &Base,
    v: &Variant<EffectConfig>,
) -> Result<Vec<(Option<String>, Scene)>, String> {
    let base_dir = ls.base.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut out = match base {
        Base::Scene => {
            let l = scene::load_with(&ls.base, &v.sets).map_err(|e| e.to_string())?;
            vec![(None, l.scene)]
        }
        Base::Compare(_) => {
            let l = load_compare::<Method, EffectConfig>(&ls.base, &v.sets)
                .map_err(|e| e.to_string())?;
            l.compare
                .methods
                .iter()
                .zip(l.compare.scenes())
                .map(|(b, s)| (Some(b.label.clone()), s))
                .collect()
        }
    };
    for (block, list) in &v.effects {
        for (label, s) in out.iter_mut() {
            if label.as_deref().unwrap_or("") == block.as_str() {
                s.effects = list.clone();
            }
        }
    }
    let file = ls.base.display().to_string();
    for (label, s) in out.iter_mut() {
        let mut val = Validator::default();
        s.validate(&mut val);
        if let Some((field, msg)) = val.errors.into_iter().next() {
            let at = label
                .as_deref()
                .map(|l| format!(" [{l}]"))
                .unwrap_or_default();
            return Err(format!("{file}{at}: field `{field}`: {msg}"));
        }
        scene::check_geometry(s, &base_dir, "", &file).map_err(|e| e.to_string())?;
        *s = absolute_import(s, &base_dir);
        s.output.dir = None;
    }
    Ok(out)
}

/// The study-file error for a variant the base refuses: at the first axis entry whose value
/// alone is refused, else at `axes` naming the variant's combination.
fn blame(ls: &LoadedStudy, base: &Base, v: &Variant<EffectConfig>, err: String) -> SceneError {
    let s = &ls.study;
    for (a, (axis, k)) in s.axes.iter().zip(&v.choice).enumerate() {
        let Some(k) = *k else { continue };
        let mut alone = s.variant(0);
        alone.sets = s.sets.clone();
        alone.effects.clear();
        match axis {
            StudyAxis::Set { path, values } => {
                alone
                    .sets
                    .push(format!("{}={}", path.trim(), values[k].trim()))
            }
            StudyAxis::Effects { block, lists } => {
                alone.effects.push((block.clone(), lists[k].clone()))
            }
        }
        if let Err(e) = expand(ls, base, &alone) {
            return ls.error(
                &axis.value_field(a, k),
                format!("`{}` = {}: {e}", axis.key(), axis.value_text(k)),
            );
        }
    }
    let combo: Vec<String> = v
        .overrides
        .iter()
        .map(|(k, x)| format!("{k}={x}"))
        .collect();
    ls.error(
        "axes",
        format!("variant {} ({}): {err}", v.index, combo.join(", ")),
    )
}

/// Reads a study file, expands every variant and checks every scene (see the module docs).
pub fn plan(path: &Path, out: Option<&Path>) -> Result<Plan, String> {
    let ls: LoadedStudy = load_study(path).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(&ls.base).map_err(|e| {
        ls.error("base", format!("{}: {e}", ls.base.display()))
            .to_string()
    })?;
    let base = match first_ident(&text) {
        "Compare" => {
            let c =
                load_compare::<Method, EffectConfig>(&ls.base, &[]).map_err(|e| e.to_string())?;
            Base::Compare(c.compare.methods.iter().map(|b| b.label.clone()).collect())
        }
        _ => Base::Scene,
    };
    // Effects axes must name a block of a compare base, and none of a scene.
    for (a, axis) in ls.study.axes.iter().enumerate() {
        if let StudyAxis::Effects { block, .. } = axis {
            let field = format!("axes[{a}].block");
            match &base {
                Base::Scene if !block.is_empty() => {
                    return Err(ls
                        .error(&field, format!("the base is a scene, which has no method blocks; got {block:?}"))
                        .to_string())
                }
                Base::Compare(labels) if !labels.contains(block) => {
                    return Err(ls
                        .error(
                            &field,
                            format!(
                                "the base is a compare file: name one of its method blocks ({}), got {block:?}",
                                labels.join(", ")
                            ),
                        )
                        .to_string())
                }
                _ => {}
            }
        }
    }
    // The study's own overrides first, so their errors are located at `sets`.
    let mut fixed = ls.study.variant(0);
    fixed.sets = ls.study.sets.clone();
    fixed.effects.clear();
    if let Err(e) = expand(&ls, &base, &fixed) {
        return Err(ls.error("sets", e).to_string());
    }
    let mut tasks = Vec::new();
    for v in ls.study.variants() {
        let runs = expand(&ls, &base, &v).map_err(|e| blame(&ls, &base, &v, e).to_string())?;
        let vfolder = v.folder(&ls.study);
        for (label, scene) in runs {
            let index = tasks.len();
            let folder = match &label {
                None => vfolder.clone(),
                // `KKKK-label-…`: the task number, the block, the variant's overrides.
                Some(l) => format!("{index:04}-{l}{}", &vfolder[4..]),
            };
            tasks.push(Task {
                index,
                variant: v.clone(),
                label,
                folder,
                scene,
            });
        }
    }
    let dir = ls.study.output_dir(out);
    Ok(Plan {
        study: ls,
        tasks,
        dir,
    })
}

/// Where a run stands in the study folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum State {
    /// Never started.
    New,
    /// Finished: `summary.json` of this scene, not interrupted.
    Finished,
    /// Interrupted with a checkpoint of this scene: to resume.
    Resumable,
    /// Started but neither finished nor resumable (or run on another scene): to rerun.
    Stale(String),
}

/// The state of run `t` (see the module docs).
pub fn state(plan: &Plan, t: &Task) -> State {
    run_state(&plan.run_dir(t), &t.scene)
}

/// The state of the run folder `d` for `scene`: finished when its `summary.json` exists, it
/// did not stop by a signal and its `scene.ron` is `scene`; resumable with a checkpoint of
/// `scene`; new when nothing was written; stale otherwise.
pub fn run_state(d: &Path, scene: &Scene) -> State {
    let written = std::fs::read_to_string(d.join("scene.ron")).ok();
    let same = written.as_deref() == Some(scene.to_ron().as_str());
    let summary: Option<serde_json::Value> = std::fs::read_to_string(d.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let checkpoint = d.join(crate::checkpoint::FILE).is_file();
    let interrupted = summary
        .as_ref()
        .is_some_and(|s| s["stop"].as_str() == Some("Interrupted"));
    match (&written, same, &summary) {
        (None, _, None) if !d.join("curve.csv").exists() => State::New,
        (Some(_), false, _) => State::Stale("its scene.ron is not this variant's scene".into()),
        (_, true, Some(_)) if !interrupted && !checkpoint => State::Finished,
        (_, true, _) if checkpoint => State::Resumable,
        _ => State::Stale("it was stopped without a checkpoint".into()),
    }
}

/// The arguments of the `saxum` process that brings run `t` to its end from `state`.
fn job_args(plan: &Plan, t: &Task, st: &State, threads: usize, every: &str) -> Vec<OsString> {
    run_args(&plan.scene_file(t), &plan.run_dir(t), st, threads, every)
}

/// The arguments of the `saxum` process that brings the run of `scene_file` in `run_dir`
/// to its end from `st`: `resume` from a checkpoint, else `run` (with `--overwrite` over a
/// stale folder).
pub fn run_args(
    scene_file: &Path,
    run_dir: &Path,
    st: &State,
    threads: usize,
    every: &str,
) -> Vec<OsString> {
    let common: Vec<OsString> = vec![
        "--threads".into(),
        threads.to_string().into(),
        "--checkpoint-every".into(),
        every.into(),
    ];
    let mut a: Vec<OsString> = match st {
        State::Resumable => vec!["resume".into(), run_dir.into()],
        _ => vec![
            "run".into(),
            scene_file.into(),
            "--out".into(),
            run_dir.into(),
        ],
    };
    if matches!(st, State::Stale(_)) {
        a.push("--overwrite".into());
    }
    a.extend(common);
    a
}

fn mkdirs(dir: &Path) -> Result<(), String> {
    for sub in ["scenes", "variants", "logs"] {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    Ok(())
}

/// Options of [`run_sweep`].
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Threads per run.
    pub threads: Option<usize>,
    /// Runs at a time.
    pub jobs: Option<usize>,
    /// Run only this run.
    pub only: Option<usize>,
    /// Checkpoint cadence passed to each run.
    pub checkpoint_every: String,
    /// Print what happens.
    pub verbose: bool,
}

/// Runs the unfinished runs of the plan (all, or `opts.only`) and, unless `only`, writes
/// the table. A failed run is an error after the table is written.
pub fn run_sweep(plan: &Plan, opts: &SweepOptions) -> Result<(), String> {
    let n = plan.tasks.len();
    let selected: Vec<&Task> = match opts.only {
        Some(k) if k >= n => {
            return Err(format!(
                "--variant {k}: {} has {n} runs (0 to {})",
                plan.study.path.display(),
                n - 1
            ))
        }
        Some(k) => vec![&plan.tasks[k]],
        None => plan.tasks.iter().collect(),
    };
    mkdirs(&plan.dir)?;
    let mut todo: Vec<(&Task, State)> = Vec::new();
    let mut kept = 0;
    for t in selected {
        if let Some(pid) = runner::still_running(&plan.log(t)) {
            return Err(format!(
                "{}: run {} is still being run by process {pid} (of an earlier sweep); wait \
                 for it to end or stop it",
                plan.dir.display(),
                t.folder
            ));
        }
        let f = plan.scene_file(t);
        write_atomic(&f, t.scene.to_ron().as_bytes())
            .map_err(|e| format!("{}: {e}", f.display()))?;
        match state(plan, t) {
            State::Finished => kept += 1,
            s => todo.push((t, s)),
        }
    }
    let (threads, at_once) = runner::share(todo.len(), runner::cores(), opts.threads, opts.jobs);
    if opts.verbose {
        println!(
            "study           {} ({} runs; {kept} finished earlier, {} to run, {at_once} at a \
             time, {threads} thread(s) each) -> {}",
            plan.study.study.name,
            n,
            todo.len(),
            plan.dir.display()
        );
        for (t, s) in &todo {
            match s {
                State::Resumable => println!("[{}] resumes from its checkpoint", t.folder),
                State::Stale(why) => println!("[{}] runs again: {why}", t.folder),
                _ => {}
            }
        }
    }
    let jobs: Vec<Job> = todo
        .iter()
        .map(|(t, s)| Job {
            label: t.folder.clone(),
            args: job_args(plan, t, s, threads, &opts.checkpoint_every),
            log: plan.log(t),
        })
        .collect();
    let exe = crate::runner::saxum_exe()?;
    let bar = (opts.verbose && std::io::stderr().is_terminal() && !jobs.is_empty()).then(|| {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} runs, ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    });
    let say = |line: String| match &bar {
        Some(b) => b.println(line),
        None if opts.verbose => println!("{line}"),
        None => {}
    };
    let t0 = Instant::now();
    let mut done = 0usize;
    let mut failed = Vec::new();
    let result = runner::run_all(&exe, &jobs, at_once, |ev| match ev {
        Event::Started(_, j) => say(format!("[{}] started (log {})", j.label, j.log.display())),
        Event::Finished(_, j, o) => {
            done += 1;
            // Runs left over the rate so far, in whole batches of `at_once`.
            let left = jobs.len() - done;
            let eta = t0.elapsed().as_secs_f64() / done as f64 * left as f64;
            if o.status != 0 {
                failed.push(format!(
                    "{} (exit {}, log {})",
                    j.label,
                    o.status,
                    j.log.display()
                ));
            }
            say(format!(
                "[{}] {} in {:.1} s; {done}/{} done, about {:.0} s left",
                j.label,
                if o.status == 0 {
                    "finished".to_string()
                } else {
                    format!("FAILED (exit {})", o.status)
                },
                o.wall_s,
                jobs.len(),
                eta
            ));
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    result?;
    if opts.only.is_none() {
        let written = table::write(plan)?;
        if opts.verbose {
            println!("table           {}", written.md.display());
        }
    }
    if !failed.is_empty() {
        return Err(format!(
            "{}: run(s) failed: {}",
            plan.dir.display(),
            failed.join(", ")
        ));
    }
    Ok(())
}

/// `saxum sweep` (see [`SweepArgs`]).
pub fn main(args: &SweepArgs) -> Result<(), String> {
    if args.threads == Some(0) || args.jobs == Some(0) {
        return Err("--threads and --jobs must be >= 1".into());
    }
    let plan = plan(&args.study, args.out.as_deref())?;
    if let Some(dir) = &args.emit_slurm {
        let script = slurm::emit(plan_abs(&args.study, plan)?, dir, args)?;
        println!("wrote {}", script.display());
        println!(
            "submit it with `sbatch {}`; then `saxum sweep {} --collect{}` writes the table",
            script.display(),
            args.study.display(),
            args.out
                .as_ref()
                .map(|o| format!(" --out {}", o.display()))
                .unwrap_or_default()
        );
        return Ok(());
    }
    if args.check {
        println!(
            "{}: ok ({} runs, {:?} of {} axes) -> {}",
            args.study.display(),
            plan.tasks.len(),
            plan.study.study.combine,
            plan.study.study.axes.len(),
            plan.dir.display()
        );
        for t in &plan.tasks {
            let st = match state(&plan, t) {
                State::New => "not started".to_string(),
                State::Finished => "finished".into(),
                State::Resumable => "interrupted, resumes from its checkpoint".into(),
                State::Stale(why) => format!("runs again: {why}"),
            };
            println!("  {}  {st}", t.folder);
        }
        return Ok(());
    }
    if args.collect {
        let w = table::write(&plan)?;
        println!(
            "collected       {} of {} runs -> {}, {}",
            w.finished,
            plan.tasks.len(),
            w.csv.display(),
            w.md.display()
        );
        if !w.missing.is_empty() {
            return Err(format!(
                "{} run(s) not finished: {}; the table holds the finished ones",
                w.missing.len(),
                w.missing.join(", ")
            ));
        }
        return Ok(());
    }
    run_sweep(
        &plan,
        &SweepOptions {
            threads: args.threads,
            jobs: args.jobs,
            only: args.variant,
            checkpoint_every: args.checkpoint_every.clone(),
            verbose: true,
        },
    )
}

/// The plan with an absolute study folder (a job script runs from anywhere).
fn plan_abs(_study: &Path, mut plan: Plan) -> Result<Plan, String> {
    plan.dir =
        std::path::absolute(&plan.dir).map_err(|e| format!("{}: {e}", plan.dir.display()))?;
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::first_ident;

    #[test]
    fn the_base_kind_is_its_first_identifier() {
        assert_eq!(first_ident("// c\n/* x */ Compare(name: 1)"), "Compare");
        assert_eq!(first_ident("\u{feff}  Scene("), "Scene");
        assert_eq!(first_ident("(name: \"x\")"), "");
    }
}
