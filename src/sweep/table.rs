//! The study table: `study.csv` (one row per finished run: its number, folder, method block,
//! the value of every axis, every quantity of [`crate::results::table`] in the unit of its
//! key, every scalar of `summary.json` as `summary.<path>` and of `analysis.json` as
//! `analysis.<path>`), `study.md` (the main
//! quantities as text) and, for each axis of two or more values that are all numbers (not the
//! `seed` axis: realisations are no parameter), the figure `figures/sweep_<axis>.png|svg`
//! (the axis key with `_` for every other character than letters and digits): each main
//! metric against that parameter, one series per combination of the other axes' values.

use super::{one_at_a_time, state, Plan, State, Task};
use crate::results::{load_run, table, Quantity, RunOutcome};
use saxum_analysis::plot::{sweep_figure, SweepPanel};
use saxum_core::io::write_atomic;
use saxum_core::scene::study::{Combine, StudyAxis};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The main metrics: (quantity key, title with the unit of the key's value).
const MAIN: [(&str, &str); 12] = [
    ("E_GPa", "E (GPa)"),
    ("nu", "ν"),
    ("peak_sigma1_MPa", "peak σ1 (MPa)"),
    ("sigma_ci_MPa", "σci (MPa)"),
    ("sigma_cd_MPa", "σcd (MPa)"),
    ("onset_pct_of_peak", "localization onset (% of peak)"),
    ("band_angle_deg", "band angle to σ1 (°)"),
    ("cracks_tensile", "tensile cracks"),
    ("cracks_shear", "shear cracks"),
    ("wall_s", "wall time (s)"),
    ("particle_steps_per_s", "particle-steps/s"),
    ("peak_memory_MB", "peak memory (MB)"),
];

/// What [`write`](fn@write) wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// `study.csv`.
    pub csv: PathBuf,
    /// `study.md`.
    pub md: PathBuf,
    /// The figures (PNG and SVG).
    pub figures: Vec<PathBuf>,
    /// Finished runs in the table.
    pub finished: usize,
    /// Folders of the runs not finished.
    pub missing: Vec<String>,
}

/// Exit status a run's stop reason stands for: 0 for a stop rule, 1 for a failure.
fn status_of(summary: &Value) -> i32 {
    match summary["stop"].as_str() {
        Some("Unstable" | "Diverged" | "StageNotReached") => 1,
        _ => 0,
    }
}

/// Every scalar of a JSON value with its dotted path; a list of scalars joined by `+`.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    flatten_with(prefix, v, out, true);
}

/// The scalars of `analysis.json`: as [`flatten`], without the rule texts (`*_rule`, `rules`)
/// and the per-frame, per-stage and per-band lists (their summaries are scalars already).
fn flatten_analysis(v: &Value, out: &mut Vec<(String, String)>) {
    flatten_with("analysis", v, out, false);
}

fn flatten_with(prefix: &str, v: &Value, out: &mut Vec<(String, String)>, lists: bool) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if !lists && (k.ends_with("rule") || k == "rules") {
                    continue;
                }
                flatten_with(&format!("{prefix}.{k}"), x, out, lists);
            }
        }
        Value::Array(a) if !lists && a.iter().any(|x| x.is_object() || x.is_array()) => {}
        // A list of (name, value) pairs, as `performance.stages`, reads as a map.
        Value::Array(a)
            if !a.is_empty()
                && a.iter().all(|x| {
                    x.as_array()
                        .is_some_and(|p| p.len() == 2 && p[0].is_string() && !p[1].is_object())
                }) =>
        {
            for p in a.iter().filter_map(Value::as_array) {
                flatten_with(&format!("{prefix}.{}", scalar(&p[0])), &p[1], out, lists);
            }
        }
        Value::Array(a) if a.iter().all(|x| !x.is_object() && !x.is_array()) => {
            let items: Vec<String> = a.iter().map(scalar).collect();
            out.push((prefix.to_string(), items.join("+")));
        }
        Value::Array(a) => {
            for (k, x) in a.iter().enumerate() {
                flatten_with(&format!("{prefix}.{k}"), x, out, lists);
            }
        }
        x => out.push((prefix.to_string(), scalar(x))),
    }
}

fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => String::new(),
        x => x.to_string(),
    }
}

/// A CSV field, quoted when it holds a comma, quote or line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A Markdown table cell (`|` escaped).
pub(super) fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The number a set value stands for: a plain number, or the one number inside a
/// one-argument variant (`Velocity(0.05)` → 0.05).
pub fn numeric(value: &str) -> Option<f64> {
    let v = value.trim();
    if let Ok(x) = v.parse::<f64>() {
        return x.is_finite().then_some(x);
    }
    let inner = v.split_once('(')?.1.strip_suffix(')')?;
    inner.trim().parse::<f64>().ok().filter(|x| x.is_finite())
}

/// A run's value of a quantity in the unit of its key, as CSV text: empty where a numeric
/// quantity (a number for some run) has none.
fn cell(q: &Quantity, k: usize) -> String {
    match q.scaled(k) {
        Some(x) => format!("{x}"),
        None if q.numbers.iter().any(Option::is_some) => String::new(),
        None => q.text[k].clone(),
    }
}

/// Writes `study.csv`, `study.md` and the figures from the finished runs of the plan.
pub fn write(plan: &Plan) -> Result<Written, String> {
    let dir = &plan.dir;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut warnings = Vec::new();
    let (mut done, mut missing): (Vec<&Task>, Vec<String>) = (Vec::new(), Vec::new());
    for t in &plan.tasks {
        match state(plan, t) {
            State::Finished => done.push(t),
            _ => missing.push(t.folder.clone()),
        }
    }
    let loaded: Vec<_> = done
        .iter()
        .map(|t| {
            let d = plan.run_dir(t);
            let summary: Value = std::fs::read_to_string(d.join("summary.json"))
                .ok()
                .and_then(|s| serde_json::from_str(&s).ok())
                .unwrap_or(Value::Null);
            let o = RunOutcome {
                label: t.folder.clone(),
                dir: d,
                status: status_of(&summary),
                wall_s: summary["performance"]["wall_s"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            };
            load_run(&o, &mut warnings)
        })
        .collect();
    let quantities: Vec<Quantity> = table(&loaded)
        .into_iter()
        .filter(|q| q.key != "exit_status")
        .collect();
    let flat: Vec<Vec<(String, String)>> = loaded
        .iter()
        .zip(&done)
        .map(|(l, t)| {
            let mut f = Vec::new();
            flatten("summary", &l.summary, &mut f);
            let analysis: Option<Value> =
                std::fs::read_to_string(plan.run_dir(t).join("analysis.json"))
                    .ok()
                    .and_then(|s| serde_json::from_str(&s).ok());
            if let Some(a) = analysis {
                flatten_analysis(&a, &mut f);
            }
            f
        })
        .collect();
    // Column order: the first run's, then any key a later run adds.
    let mut summary_keys: Vec<&str> = Vec::new();
    for f in &flat {
        for (k, _) in f {
            if !summary_keys.contains(&k.as_str()) {
                summary_keys.push(k);
            }
        }
    }
    let s = &plan.study.study;
    let blocks = plan.tasks.iter().any(|t| t.label.is_some());
    let axis_keys: Vec<String> = s.axes.iter().map(StudyAxis::key).collect();

    // study.csv
    let mut head = vec!["run".to_string(), "folder".to_string()];
    if blocks {
        head.push("block".into());
    }
    head.extend(axis_keys.iter().cloned());
    head.extend(quantities.iter().map(|q| q.key.to_string()));
    head.extend(summary_keys.iter().map(|k| k.to_string()));
    let mut csv = head
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    for (k, t) in done.iter().enumerate() {
        let mut row = vec![t.index.to_string(), t.folder.clone()];
        if blocks {
            row.push(t.label.clone().unwrap_or_default());
        }
        row.extend(t.variant.overrides.iter().map(|(_, v)| v.clone()));
        row.extend(quantities.iter().map(|q| cell(q, k)));
        for key in &summary_keys {
            let v = flat[k]
                .iter()
                .find(|(n, _)| n == key)
                .map(|(_, v)| v.clone());
            row.push(v.unwrap_or_default());
        }
        csv += &(row
            .iter()
            .map(|c| csv_field(c))
            .collect::<Vec<_>>()
            .join(",")
            + "\n");
    }
    let csv_path = dir.join("study.csv");
    write_atomic(&csv_path, csv.as_bytes()).map_err(|e| format!("{}: {e}", csv_path.display()))?;

    // Figures: each main metric against each numeric axis.
    let mut figures = Vec::new();
    let by_key = |key: &str| quantities.iter().find(|q| q.key == key);
    for (a, axis) in s.axes.iter().enumerate() {
        // Seeds are realisations, not a parameter; a single value draws no curve.
        let StudyAxis::Set { values, path } = axis else {
            continue;
        };
        if path.trim() == "seed" || values.len() < 2 {
            continue;
        }
        let xs: Option<Vec<f64>> = values.iter().map(|v| numeric(v)).collect();
        let (Some(xs), false) = (xs, done.is_empty()) else {
            continue;
        };
        let mut panels = Vec::new();
        for (key, title) in MAIN {
            let Some(q) = by_key(key) else { continue };
            // Series: the runs that share every other axis value (and block).
            let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
            for (k, t) in done.iter().enumerate() {
                let (Some(y), Some(c)) = (q.scaled(k), t.variant.choice[a]) else {
                    continue;
                };
                let mut others: Vec<String> = t
                    .variant
                    .overrides
                    .iter()
                    .enumerate()
                    .filter(|(b, _)| *b != a)
                    .map(|(_, (n, v))| format!("{n}={v}"))
                    .collect();
                if let Some(l) = &t.label {
                    others.insert(0, l.clone());
                }
                let label = others.join(", ");
                let x = xs[c];
                match series.iter_mut().find(|(l, _)| *l == label) {
                    Some((_, p)) => p.push((x, y)),
                    None => series.push((label, vec![(x, y)])),
                }
            }
            if series.is_empty() {
                continue;
            }
            for (_, p) in series.iter_mut() {
                p.sort_by(|u, v| u.0.total_cmp(&v.0));
            }
            panels.push(SweepPanel {
                metric: title.to_string(),
                series,
            });
        }
        if panels.is_empty() {
            continue;
        }
        let key = axis.key();
        let stem: String = key
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let title = format!("{}: results against {key}", s.name);
        match sweep_figure(
            &dir.join("figures").join(format!("sweep_{stem}")),
            &title,
            &key,
            &panels,
        ) {
            Ok(f) => figures.extend(f),
            Err(e) => warnings.push(format!("figure of {key}: {e}")),
        }
    }

    // study.md
    let mut md = String::new();
    let _ = writeln!(md, "# Study: {}\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(md, "{}\n", s.description);
    }
    let _ = writeln!(
        md,
        "Study file `{}`, base `{}`, {} runs ({:?} of {} axes); {} finished. Every value of \
         every run is in `study.csv` (quantities in the unit of their column key, and every \
         scalar of each `summary.json`). Conventions: compression positive, SI units \
         (stresses in MPa, moduli in GPa).\n",
        plan.study.path.display(),
        s.base,
        plan.tasks.len(),
        s.combine,
        s.axes.len(),
        done.len()
    );
    if !s.sets.is_empty() {
        let _ = writeln!(md, "Every run also sets: `{}`.\n", s.sets.join("`, `"));
    }
    let mut cols: Vec<String> = vec!["run".into()];
    if blocks {
        cols.push("block".into());
    }
    cols.extend(axis_keys.iter().map(|k| format!("`{k}`")));
    let md_rows: Vec<(&str, &str)> = MAIN
        .iter()
        .copied()
        .chain([("strain_bands", "strain bands"), ("stop", "stop")])
        .filter(|(k, _)| by_key(k).is_some())
        .collect();
    cols.extend(md_rows.iter().map(|(_, t)| t.to_string()));
    let _ = writeln!(md, "| {} |", cols.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(cols.len()));
    for (k, t) in done.iter().enumerate() {
        let mut row = vec![t.index.to_string()];
        if blocks {
            row.push(t.label.clone().unwrap_or_default());
        }
        row.extend(
            t.variant
                .overrides
                .iter()
                .map(|(_, v)| format!("`{}`", md_cell(v))),
        );
        for (key, _) in &md_rows {
            if let Some(q) = by_key(key) {
                row.push(md_cell(&q.text[k]));
            }
        }
        let _ = writeln!(md, "| {} |", row.join(" | "));
    }
    let runs: Vec<one_at_a_time::Run> = done
        .iter()
        .map(|t| one_at_a_time::Run {
            variant: &t.variant,
            label: t.label.as_deref(),
        })
        .collect();
    if s.combine == Combine::OneAtATime {
        md.push_str(&one_at_a_time::ablation_table(&runs, &quantities));
    }
    if s.accuracy_cost {
        let (text, figs) =
            one_at_a_time::accuracy_cost(dir, s, &runs, &quantities, &flat, &mut warnings);
        md.push_str(&text);
        figures.extend(figs);
    }
    if !figures.is_empty() {
        md.push_str("\n## Figures\n\n");
        for f in figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            let rel = f.strip_prefix(dir).unwrap_or(f);
            let _ = writeln!(md, "![{}]({})\n", rel.display(), rel.display());
        }
    }
    if !missing.is_empty() {
        md.push_str("\n## Not finished\n\n");
        for m in &missing {
            let _ = writeln!(md, "- `{m}`");
        }
    }
    md.push_str("\n## Runs\n\n");
    for t in &done {
        let _ = writeln!(
            md,
            "- {}: run folder `variants/{}/` (its own `report.md`), scene `scenes/{}.ron`",
            t.index, t.folder, t.folder
        );
    }
    if !warnings.is_empty() {
        md.push_str("\n## Warnings\n\n");
        for w in &warnings {
            let _ = writeln!(md, "- {w}");
        }
    }
    let md_path = dir.join("study.md");
    write_atomic(&md_path, md.as_bytes()).map_err(|e| format!("{}: {e}", md_path.display()))?;
    Ok(Written {
        csv: csv_path,
        md: md_path,
        figures,
        finished: done.len(),
        missing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_analysis_keeps_its_scalars_without_rules_and_frame_lists() {
        let v: Value = serde_json::from_str(
            r#"{"curve": {"young_modulus": 1e10, "modulus_rule": "text", "stages": [{"a": 1}]},
                "localization": {"onset": {"frames": [{"i": 0}], "baseline": 0.1}, "rules": "x"}}"#,
        )
        .unwrap();
        let mut out = Vec::new();
        flatten_analysis(&v, &mut out);
        let keys: Vec<&str> = out.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "analysis.curve.young_modulus",
                "analysis.localization.onset.baseline"
            ]
        );
    }

    #[test]
    fn set_values_stand_for_their_number() {
        assert_eq!(numeric(" 15e9 "), Some(15e9));
        assert_eq!(numeric("Velocity(0.05)"), Some(0.05));
        assert_eq!(numeric("Coordination(10.0)"), Some(10.0));
        assert_eq!(numeric("Linear(strain_ratio: 3.0)"), None);
        assert_eq!(numeric("true"), None);
    }

    #[test]
    fn csv_fields_are_quoted_when_needed_and_json_is_flattened() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
        let v: Value = serde_json::from_str(
            r#"{"a": 1.5, "b": {"c": "x", "d": [1, 2]}, "e": [{"f": true}], "g": null,
                "h": [["setup", 0.5], ["step", 2]]}"#,
        )
        .unwrap();
        let mut out = Vec::new();
        flatten("s", &v, &mut out);
        let got: Vec<(&str, &str)> = out.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        assert_eq!(
            got,
            [
                ("s.a", "1.5"),
                ("s.b.c", "x"),
                ("s.b.d", "1+2"),
                ("s.e.0.f", "true"),
                ("s.g", ""),
                ("s.h.setup", "0.5"),
                ("s.h.step", "2"),
            ]
        );
    }
}
