//! `saxum compare`: one specimen — the same particles, geometry, material, loading and stop
//! rule — under two or more methods, and a report that sets their results side by side.
//!
//! Input: a compare file ([`saxum_core::scene::compare`]) or two or more scene files that share
//! seed, specimen, material, loading and stop rule (checked; the first shared field in which
//! they differ is named). The specimen is generated once and written to
//! `DIR/specimen.xyzr`; each method runs in its own `saxum run` process on that file (so every
//! run has its own wall time and peak memory), as many at a time as the cores allow. Each run
//! folder is `DIR/<label>/`; the comparison writes `DIR/report.md`, `DIR/compare.json` and
//! `DIR/figures/compare_*.png|svg` ([`saxum_analysis::plot::compare_figures`]).

pub use crate::results::RunOutcome;
use crate::results::{load_run, rel, table, Loaded};
use crate::run::prepare_on;
use crate::runner::{run_all, Event, Job};
use crate::scene::{self, EffectConfig, LoadedScene, Method, Scene};
use saxum_core::io::write_atomic;
use saxum_core::scene::compare::{load_compare, shared_difference};
use saxum_core::scene::MethodSpec;
use saxum_core::specimen::{self, Shape, Specimen, SpecimenConfig};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A compare file of this build.
pub type Compare = saxum_core::scene::compare::Compare<Method, EffectConfig>;

/// What to compare: the runs' scenes (one specimen, one loading) and where they came from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Name of the comparison (default folder `runs/<name>`).
    pub name: String,
    /// Free text.
    pub description: String,
    /// (label, scene) per method, in order.
    pub runs: Vec<(String, Scene)>,
    /// Folder against which relative specimen paths resolve.
    pub base_dir: PathBuf,
    /// The input file(s), for messages.
    pub source: String,
    /// Output folder named by the input (`output.dir`).
    pub out: Option<PathBuf>,
}

/// Reads a compare file (with `--set` overrides: shared `path=value`, or `LABEL.path=value`
/// for one method block).
pub fn plan_from_file(path: &Path, sets: &[String]) -> Result<Plan, String> {
    let l = load_compare::<Method, EffectConfig>(path, sets).map_err(|e| e.to_string())?;
    let c = &l.compare;
    Ok(Plan {
        name: c.name.clone(),
        description: c.description.clone(),
        runs: c
            .methods
            .iter()
            .zip(c.scenes())
            .map(|(b, s)| (b.label.clone(), s))
            .collect(),
        base_dir: l.base_dir.clone(),
        source: path.display().to_string(),
        out: c.output.dir.as_ref().map(PathBuf::from),
    })
}

/// Reads two or more scene files that must share seed, specimen, material, loading and stop;
/// labels are the method names (the file stems where two files use one method).
pub fn plan_from_scenes(paths: &[PathBuf], sets: &[String]) -> Result<Plan, String> {
    let loaded: Vec<LoadedScene> = paths
        .iter()
        .map(|p| scene::load_with(p, sets).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    // Import paths resolve against each file's folder: compare the resolved files.
    let resolved: Vec<Scene> = loaded
        .iter()
        .map(|l| absolute_import(&l.scene, &l.base_dir))
        .collect();
    for (k, s) in resolved.iter().enumerate().skip(1) {
        if let Some((field, a, b)) = shared_difference(&resolved[0], s) {
            return Err(format!(
                "{} and {} differ in `{field}`: a comparison runs one specimen and one loading \
                 under each method.\n  {}: {a}\n  {}: {b}",
                paths[0].display(),
                paths[k].display(),
                paths[0].display(),
                paths[k].display()
            ));
        }
    }
    let methods: Vec<&str> = resolved.iter().map(|s| s.method.name()).collect();
    let labels: Vec<String> = resolved
        .iter()
        .zip(paths)
        .map(|(s, p)| {
            let m = s.method.name();
            if methods.iter().filter(|&&x| x == m).count() > 1 {
                p.file_stem()
                    .map(|x| x.to_string_lossy().into_owned())
                    .unwrap_or_else(|| m.to_string())
            } else {
                m.to_string()
            }
        })
        .collect();
    for (k, l) in labels.iter().enumerate() {
        if labels[..k].contains(l) {
            return Err(format!(
                "{} and another scene get the same label `{l}`: rename one file",
                paths[k].display()
            ));
        }
    }
    let name = resolved[0]
        .name
        .strip_suffix(&format!("-{}", methods[0]))
        .unwrap_or(&resolved[0].name)
        .to_string()
        + "-compare";
    Ok(Plan {
        name,
        description: resolved[0].description.clone(),
        runs: labels.into_iter().zip(resolved).collect(),
        base_dir: PathBuf::from("."),
        source: paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" + "),
        out: None,
    })
}

/// The scene with an `Import` path made absolute against `base`.
pub(crate) fn absolute_import(s: &Scene, base: &Path) -> Scene {
    let mut s = s.clone();
    if let SpecimenConfig::Import { path } = &mut s.specimen {
        let p = base.join(&*path);
        *path = std::path::absolute(&p)
            .unwrap_or(p)
            .to_string_lossy()
            .into_owned();
    }
    s
}

/// Options of [`run_compare`].
#[derive(Debug, Clone, Default)]
pub struct CompareOptions {
    /// Output folder override.
    pub out: Option<PathBuf>,
    /// rayon threads per run (default: the cores shared among the runs).
    pub threads: Option<usize>,
    /// Runs at a time (default: as many as the cores allow at `threads` each).
    pub jobs: Option<usize>,
    /// Replace an earlier comparison in the folder.
    pub overwrite: bool,
    /// Print one line per started and finished run.
    pub verbose: bool,
}

/// What [`run_compare`] produced.
#[derive(Debug, Clone)]
pub struct CompareResult {
    /// The comparison folder.
    pub dir: PathBuf,
    /// Each run.
    pub runs: Vec<RunOutcome>,
    /// `report.md`.
    pub report: PathBuf,
}

const SPECIMEN_FILE: &str = "specimen.xyzr";
const HEADER: &str = "# saxum-specimen";

/// Writes a specimen as an `x y z r` file whose `# saxum-specimen` comment lines keep the
/// generating shape and the lattice spacing, so [`read_specimen`] restores it exactly (numbers
/// in shortest round-trip form). Other readers see a plain `x y z r` file.
pub fn write_specimen(path: &Path, s: &Specimen) -> Result<(), String> {
    write_atomic(path, specimen_text(s)?.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// The text [`write_specimen`] writes.
pub fn specimen_text(s: &Specimen) -> Result<String, String> {
    let mut t = String::with_capacity(80 * s.len() + 200);
    let _ = writeln!(t, "# {} spheres: x y z r (m), written by saxum", s.len());
    if let Some(shape) = &s.shape {
        let _ = writeln!(
            t,
            "{HEADER} shape: {}",
            ron::ser::to_string(shape).map_err(|e| e.to_string())?
        );
    }
    if let Some(dx) = s.lattice_spacing {
        let _ = writeln!(t, "{HEADER} lattice_spacing: {dx}");
    }
    for (c, r) in s.centers.iter().zip(&s.radii) {
        let _ = writeln!(t, "{} {} {} {}", c.x, c.y, c.z, r);
    }
    Ok(t)
}

/// Reads a specimen written by [`write_specimen`] (or any `x y z r` file: then without shape
/// and lattice spacing).
pub fn read_specimen(path: &Path) -> Result<Specimen, String> {
    let name = path.display();
    let sp = specimen::read_xyzr(path).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let (mut shape, mut dx) = (None, None);
    for (k, line) in text.lines().enumerate() {
        let Some(rest) = line.strip_prefix(HEADER) else {
            continue;
        };
        let rest = rest.trim();
        if let Some(v) = rest.strip_prefix("shape:") {
            shape = Some(
                ron::from_str::<Shape>(v.trim())
                    .map_err(|e| format!("{name}:{}: shape `{}`: {e}", k + 1, v.trim()))?,
            );
        } else if let Some(v) = rest.strip_prefix("lattice_spacing:") {
            let x: f64 = v.trim().parse().map_err(|_| {
                format!(
                    "{name}:{}: lattice_spacing `{}` is not a number",
                    k + 1,
                    v.trim()
                )
            })?;
            if !(x.is_finite() && x > 0.0) {
                return Err(format!(
                    "{name}:{}: lattice_spacing must be > 0, got {x}",
                    k + 1
                ));
            }
            dx = Some(x);
        } else {
            return Err(format!("{name}:{}: unknown header `{rest}`", k + 1));
        }
    }
    Ok(Specimen::new(sp.centers, sp.radii, shape, dx))
}

/// Checks that a specimen read from a file is the one the scene describes (count, lattice
/// spacing, shape), so a run never mixes one scene with another scene's particles.
pub fn check_specimen(cfg: &SpecimenConfig, s: &Specimen, file: &Path) -> Result<(), String> {
    let f = file.display();
    match cfg {
        SpecimenConfig::Packing { shape, count, .. } => {
            if s.len() != *count {
                return Err(format!(
                    "{f}: {} spheres, the scene's specimen.Packing.count is {count}",
                    s.len()
                ));
            }
            if s.shape.as_ref() != Some(shape) {
                return Err(format!(
                    "{f}: the file's shape differs from specimen.Packing.shape"
                ));
            }
        }
        SpecimenConfig::Lattice { spacing, shape, .. } => {
            if s.lattice_spacing != Some(*spacing) || s.shape.as_ref() != Some(shape) {
                return Err(format!(
                    "{f}: not the scene's lattice (spacing {spacing} m and shape of specimen.Lattice)"
                ));
            }
        }
        SpecimenConfig::Import { .. } => {
            if s.lattice_spacing.is_some() {
                return Err(format!("{f}: a lattice, the scene imports a packing"));
            }
        }
    }
    Ok(())
}

/// Files a comparison writes at its top level (removed by `--overwrite`, with the run folders).
const OWN_FILES: [&str; 4] = ["report.md", "compare.json", SPECIMEN_FILE, "figures"];

/// Runs the plan and writes the comparison folder (see the module docs). A run that fails is
/// reported (its log in `DIR/logs/`) and makes the result an error after the report is written.
pub fn run_compare(plan: &Plan, opts: &CompareOptions) -> Result<CompareResult, String> {
    let dir = opts
        .out
        .clone()
        .or_else(|| plan.out.clone())
        .unwrap_or_else(|| PathBuf::from("runs").join(&plan.name));
    let earlier: Vec<PathBuf> = OWN_FILES
        .iter()
        .map(|f| dir.join(f))
        .chain(plan.runs.iter().map(|(l, _)| dir.join(l)))
        .chain(["scenes", "logs"].iter().map(|f| dir.join(f)))
        .filter(|p| p.exists())
        .collect();
    if !earlier.is_empty() {
        if !opts.overwrite {
            return Err(format!(
                "{}: holds an earlier comparison ({}); pass --overwrite to replace it",
                dir.display(),
                earlier
                    .iter()
                    .filter_map(|p| p.file_name())
                    .map(|n| n.to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        for p in &earlier {
            let r = if p.is_dir() {
                std::fs::remove_dir_all(p)
            } else {
                std::fs::remove_file(p)
            };
            r.map_err(|e| format!("{}: {e}", p.display()))?;
        }
    }
    for sub in ["scenes", "logs"] {
        std::fs::create_dir_all(dir.join(sub))
            .map_err(|e| format!("{}: {e}", dir.join(sub).display()))?;
    }

    // One specimen for every method; each method is set up on it before any run starts, so
    // a method that cannot run on it fails here, not after the others have run.
    let first = &plan.runs[0].1;
    let t0 = Instant::now();
    let (sp, _) = crate::specimen_cache::specimen_for(&first.specimen, first.seed, &plan.base_dir)
        .map_err(|e| format!("{}: specimen: {e}", plan.source))?;
    let gen_s = t0.elapsed().as_secs_f64();
    let sp_path = dir.join(SPECIMEN_FILE);
    write_specimen(&sp_path, &sp)?;
    let mut scene_files = Vec::new();
    for (label, s) in &plan.runs {
        let s = absolute_import(s, &plan.base_dir);
        let loaded = LoadedScene {
            scene: s.clone(),
            path: PathBuf::from(format!("{} [{label}]", plan.source)),
            base_dir: plan.base_dir.clone(),
            text: String::new(),
            warnings: Vec::new(),
        };
        prepare_on(&loaded, Some(sp.clone())).map_err(|e| format!("{label}: {e}"))?;
        let f = dir.join("scenes").join(format!("{label}.ron"));
        write_atomic(&f, s.to_ron().as_bytes()).map_err(|e| format!("{}: {e}", f.display()))?;
        scene_files.push(f);
    }

    let n = plan.runs.len();
    let (threads, jobs) = crate::runner::share(n, crate::runner::cores(), opts.threads, opts.jobs);
    if opts.verbose {
        println!(
            "specimen        {} particles, porosity {:.4} (generated in {gen_s:.1} s) -> {}",
            sp.len(),
            sp.porosity(),
            sp_path.display()
        );
        println!("runs            {n} ({jobs} at a time, {threads} thread(s) each)");
    }
    let exe = crate::runner::saxum_exe()?;
    let job_list: Vec<Job> = plan
        .runs
        .iter()
        .zip(&scene_files)
        .map(|((label, _), scene)| Job {
            label: label.clone(),
            args: vec![
                "run".into(),
                scene.into(),
                "--out".into(),
                dir.join(label).into(),
                "--threads".into(),
                threads.to_string().into(),
                "--specimen".into(),
                sp_path.clone().into(),
            ],
            log: dir.join("logs").join(format!("{label}.log")),
        })
        .collect();
    let t_all = Instant::now();
    let outcomes = run_all(&exe, &job_list, jobs, |ev| {
        if !opts.verbose {
            return;
        }
        match ev {
            Event::Started(_, j) => println!("[{}] started (log {})", j.label, j.log.display()),
            Event::Finished(_, j, o) => println!(
                "[{}] {} in {:.1} s ({:.0} s since the start)",
                j.label,
                if o.status == 0 {
                    "finished".to_string()
                } else {
                    format!("FAILED (exit {})", o.status)
                },
                o.wall_s,
                t_all.elapsed().as_secs_f64()
            ),
        }
    })?;
    let runs: Vec<RunOutcome> = plan
        .runs
        .iter()
        .zip(outcomes)
        .map(|((label, _), o)| RunOutcome {
            label: label.clone(),
            dir: dir.join(label),
            status: o.status,
            wall_s: o.wall_s,
        })
        .collect();
    let report = write_report(plan, &dir, &runs, &sp)?;
    let failed: Vec<String> = runs
        .iter()
        .filter(|r| r.status != 0)
        .map(|r| {
            format!(
                "{} (exit {}, log {})",
                r.label,
                r.status,
                dir.join("logs").join(format!("{}.log", r.label)).display()
            )
        })
        .collect();
    if !failed.is_empty() {
        return Err(format!(
            "{}: run(s) failed: {}; the report of what finished is {}",
            dir.display(),
            failed.join(", "),
            report.display()
        ));
    }
    Ok(CompareResult { dir, runs, report })
}

/// Plain sentences on where the methods agree and differ (first run as the reference).
fn findings(runs: &[Loaded]) -> Vec<String> {
    let mut out = Vec::new();
    let Some(a) = runs.first() else { return out };
    let ca = a.report.as_ref().and_then(|r| r.curve.as_ref());
    for b in &runs[1..] {
        let cb = b.report.as_ref().and_then(|r| r.curve.as_ref());
        if let (Some(x), Some(y)) = (ca, cb) {
            let d = |p: f64, q: f64| 100.0 * (q - p) / p;
            let verdict = |v: f64, tol: f64| if v.abs() <= tol { "agree" } else { "differ" };
            let de = d(x.young_modulus, y.young_modulus);
            let dp = d(x.peak.stress, y.peak.stress);
            out.push(format!(
                "{} vs {}: E {} ({:+.1}%), peak σ1 − σ3 {} ({:+.1}%), ν {:.3} vs {:.3}.",
                b.label,
                a.label,
                verdict(de, 10.0),
                de,
                verdict(dp, 10.0),
                dp,
                y.poisson_ratio,
                x.poisson_ratio
            ));
        }
        let la = a.report.as_ref().and_then(|r| r.localization.as_ref());
        let lb = b.report.as_ref().and_then(|r| r.localization.as_ref());
        if let (Some(x), Some(y)) = (la, lb) {
            let on = |l: &saxum_analysis::report::LocalizationSummary| {
                l.onset_percent_of_peak
                    .map(|p| format!("{p:.0}% of peak"))
                    .unwrap_or("after the peak".into())
            };
            out.push(format!(
                "Localization onset: {} {} , {} {}; final strain pattern: {} {}, {} {}.",
                a.label,
                on(x),
                b.label,
                on(y),
                a.label,
                x.final_bands.mode.label(),
                b.label,
                y.final_bands.mode.label()
            ));
        }
    }
    out
}

fn write_report(
    plan: &Plan,
    dir: &Path,
    outcomes: &[RunOutcome],
    sp: &Specimen,
) -> Result<PathBuf, String> {
    let mut warnings = Vec::new();
    let runs: Vec<Loaded> = outcomes
        .iter()
        .map(|o| load_run(o, &mut warnings))
        .collect();
    let first = &plan.runs[0].1;
    let mut figures = Vec::new();
    let views: Vec<saxum_analysis::plot::CompareRun> = runs
        .iter()
        .filter(|r| !r.rows.is_empty())
        .map(|r| saxum_analysis::plot::CompareRun {
            label: &r.label,
            rows: &r.rows,
            curve: r.report.as_ref().and_then(|x| x.curve.as_ref()),
            localization: r.report.as_ref().and_then(|x| x.localization.as_ref()),
            maps: r.report.as_ref().map(|x| x.maps.as_slice()).unwrap_or(&[]),
        })
        .collect();
    if first.output.plots && !views.is_empty() {
        match saxum_analysis::plot::compare_figures(&views, &plan.name, &dir.join("figures")) {
            Ok(f) => figures = f,
            Err(e) => warnings.push(format!("figures: {e}")),
        }
    }
    let t = table(&runs);
    let mut md = String::new();
    let _ = writeln!(md, "# Comparison: {}\n", plan.name);
    if !plan.description.is_empty() {
        let _ = writeln!(md, "{}\n", plan.description);
    }
    let _ = writeln!(
        md,
        "One specimen under {} methods: the same {} particles (`specimen.xyzr`, porosity {:.4}, \
         seed {}), the same loading `{}` and stop rule; input `{}`.\n",
        runs.len(),
        sp.len(),
        sp.porosity(),
        first.seed,
        ron::ser::to_string(&first.loading).unwrap_or_default(),
        plan.source
    );
    md.push_str(
        "Conventions: compression positive, SI units (stresses in MPa, moduli in GPa). \
         DEM cracks are broken bonds; GPD cracks are broken pairs (both particles of a \
         pair within the kernel support damaged past `crack_damage`), each tagged tensile or \
         shear. Damage maps show the DEM broken-bond fraction per particle and the GPD \
         damage D; strain maps the cumulative deviatoric strain of the same strain code.\n\n",
    );
    let _ = write!(md, "| quantity |");
    for r in &runs {
        let _ = write!(md, " {} |", r.label);
    }
    for r in runs.iter().skip(1) {
        let _ = write!(md, " {} vs {} |", r.label, runs[0].label);
    }
    md.push_str("\n|---|");
    for _ in 0..(2 * runs.len() - 1) {
        md.push_str("---|");
    }
    md.push('\n');
    for q in &t {
        let (name, vals, nums) = (&q.name, &q.text, &q.numbers);
        let _ = write!(md, "| {name} |");
        for v in vals {
            let _ = write!(md, " {v} |");
        }
        let numeric = !matches!(
            name.as_str(),
            "method" | "stop" | "exit status" | "threads" | "steps" | "dt (s)"
        );
        for k in 1..runs.len() {
            let d = match (numeric, nums[0], nums[k]) {
                (true, Some(a), Some(b)) => rel(a, b),
                _ => "".into(),
            };
            let _ = write!(md, " {d} |");
        }
        md.push('\n');
    }
    md.push_str("\n## Where the methods agree and differ\n\n");
    for f in findings(&runs) {
        let _ = writeln!(md, "- {f}");
    }
    md.push_str("\n## Figures\n\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let rel = f.strip_prefix(dir).unwrap_or(f);
        let _ = writeln!(md, "![{}]({})\n", rel.display(), rel.display());
    }
    md.push_str("## Runs\n\n");
    for r in &runs {
        let _ = writeln!(
            md,
            "- `{}`: run folder `{}/` (its own `report.md`), scene `scenes/{}.ron`, log `logs/{}.log`",
            r.label, r.label, r.label, r.label
        );
    }
    if !warnings.is_empty() {
        md.push_str("\n## Warnings\n\n");
        for w in &warnings {
            let _ = writeln!(md, "- {w}");
        }
    }
    let report = dir.join("report.md");
    write_atomic(&report, md.as_bytes()).map_err(|e| format!("{}: {e}", report.display()))?;
    let j = json!({
        "name": plan.name,
        "source": plan.source,
        "particles": sp.len(),
        "labels": runs.iter().map(|r| r.label.clone()).collect::<Vec<_>>(),
        "table": t.iter().map(|q| json!({"quantity": q.name, "key": q.key, "values": q.text, "numbers": q.numbers})).collect::<Vec<_>>(),
        "findings": findings(&runs),
        "warnings": warnings,
    });
    let p = dir.join("compare.json");
    write_atomic(
        &p,
        serde_json::to_string_pretty(&j)
            .unwrap_or_default()
            .as_bytes(),
    )
    .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use saxum_core::Vec3;

    #[test]
    fn specimen_file_round_trips_bit_for_bit() {
        // 27 spheres with coordinates that have no short decimal form.
        let mut centers = Vec::new();
        let mut radii = Vec::new();
        for k in 0..27 {
            let (a, b, c) = ((k % 3) as f64, ((k / 3) % 3) as f64, (k / 9) as f64);
            centers.push(Vec3::new(
                (a + 0.5) / 30.0,
                (b + 0.5) / 30.0 + 1e-17,
                (c + 0.5) / 30.0 * (1.0 + 1e-15),
            ));
            radii.push(1.0 / 60.0 - 1e-4 / 3.0 * (k % 2) as f64);
        }
        let shape = Shape::Box {
            size: [0.1, 0.2 / 3.0, 0.1],
        };
        let s = Specimen::new(centers, radii, Some(shape), Some(0.005 / 3.0));
        let p = std::env::temp_dir().join(format!("saxum-spec-{}.xyzr", std::process::id()));
        write_specimen(&p, &s).unwrap();
        let r = read_specimen(&p).unwrap();
        assert_eq!(r, s);
        // Another scene's specimen is refused.
        let other = SpecimenConfig::Packing {
            shape,
            count: 3,
            radius_ratio: 2.0,
            compaction: Default::default(),
        };
        let e = check_specimen(&other, &r, &p).unwrap_err();
        assert!(e.contains("27 spheres") && e.contains("count is 3"), "{e}");
        std::fs::remove_file(&p).unwrap();
    }
}
