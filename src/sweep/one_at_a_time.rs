//! The sections of `study.md` for one-at-a-time studies (`combine: OneAtATime`): the change
//! of every output against the base run (an ablation), and, for `accuracy_cost: true`, each
//! knob's error of E, peak σ1 and band angle against its most accurate value, with the cost
//! (wall time, particle-steps), the Pareto front and the cheapest setting per target accuracy.

use super::table::md_cell;
use super::Study;
use crate::results::Quantity;
use crate::scene::EffectConfig;
use saxum_analysis::plot::{pareto_figure, SweepPanel};
use saxum_core::scene::study::Variant;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A finished run of the study, in table order: its variant and method block.
pub struct Run<'a> {
    /// The variant it ran.
    pub variant: &'a Variant<EffectConfig>,
    /// The method block (compare base), else None.
    pub label: Option<&'a str>,
}

impl Run<'_> {
    fn is_base(&self) -> bool {
        self.variant.choice.iter().all(Option::is_none)
    }
}

/// How an ablation's change of one quantity is measured: relative to the base (`%`) or as a
/// difference in the quantity's unit, and the change above which the quantity counts as
/// moved.
enum Change {
    /// Relative change (fraction) above which it moved; counts also need `floor` more or less.
    Relative { moved: f64, floor: f64 },
    /// Absolute change (unit of the key) above which it moved.
    Absolute { moved: f64, unit: &'static str },
}

/// The quantities of the ablation table, with how their change is judged: 5% for moduli,
/// stresses and crack counts (and at least 20 cracks), 0.02 for ν, 5 points of the peak for
/// the localization onset, 10° for the band angle.
const ABLATION: [(&str, &str, Change); 10] = [
    (
        "E_GPa",
        "E",
        Change::Relative {
            moved: 0.05,
            floor: 0.0,
        },
    ),
    (
        "nu",
        "ν",
        Change::Absolute {
            moved: 0.02,
            unit: "",
        },
    ),
    (
        "peak_sigma1_MPa",
        "peak",
        Change::Relative {
            moved: 0.05,
            floor: 0.0,
        },
    ),
    (
        "sigma_ci_MPa",
        "σci",
        Change::Relative {
            moved: 0.05,
            floor: 0.0,
        },
    ),
    (
        "sigma_cd_MPa",
        "σcd",
        Change::Relative {
            moved: 0.05,
            floor: 0.0,
        },
    ),
    (
        "onset_pct_of_peak",
        "onset",
        Change::Absolute {
            moved: 5.0,
            unit: " pts",
        },
    ),
    (
        "band_angle_deg",
        "band angle",
        Change::Absolute {
            moved: 10.0,
            unit: "°",
        },
    ),
    (
        "cracks_tensile",
        "tensile cracks",
        Change::Relative {
            moved: 0.05,
            floor: 20.0,
        },
    ),
    (
        "cracks_shear",
        "shear cracks",
        Change::Relative {
            moved: 0.05,
            floor: 20.0,
        },
    ),
    (
        "wall_s",
        "wall time",
        Change::Relative {
            moved: 0.05,
            floor: 0.0,
        },
    ),
];

impl Change {
    /// The change of `x` against the base's `x0`: its cell text and its size in the unit of
    /// the threshold (a fraction, or the quantity's unit), `None` for a relative change of a
    /// zero base.
    fn of(&self, x0: f64, x: f64) -> (String, Option<f64>) {
        match self {
            Change::Relative { .. } if x0 == 0.0 => (format!("{x0} → {x}"), None),
            Change::Relative { .. } => {
                let r = (x - x0) / x0.abs();
                (format!("{:+.1}%", 100.0 * r), Some(r.abs()))
            }
            Change::Absolute { unit, .. } => {
                let d = x - x0;
                (format!("{d:+.3}{unit}").replace(".000", ""), Some(d.abs()))
            }
        }
    }

    /// Whether a change of size `size` (and `x − x0`) counts as moved, the threshold raised
    /// to `scatter` (the largest change among the seed runs) where that is larger.
    fn moved(&self, size: Option<f64>, x0: f64, x: f64, scatter: f64) -> bool {
        match (self, size) {
            (Change::Relative { moved, floor }, Some(r)) => {
                r > moved.max(scatter) && (x - x0).abs() >= *floor
            }
            (Change::Relative { floor, .. }, None) => x != x0 && (x - x0).abs() >= *floor,
            (Change::Absolute { moved, .. }, Some(d)) => d > moved.max(scatter),
            (Change::Absolute { .. }, None) => false,
        }
    }
}

/// True for a run of the study's `seed` axis (another realisation of the base).
fn is_seed(r: &Run) -> bool {
    r.variant
        .overrides
        .iter()
        .zip(&r.variant.choice)
        .any(|((key, _), c)| key == "seed" && c.is_some())
}

/// The mode of a strain-bands text without its angle (`single shear band (20°)`).
fn mode_of(q: &Quantity, i: usize) -> String {
    q.text[i].split(" (").next().unwrap_or("").to_string()
}

/// The `OneAtATime` section of `study.md`: every run's change of each quantity against the
/// base run (of the same method block), and the quantities it moves beyond the thresholds of
/// `ABLATION` (the wall time is shown, not counted). Where the study has a `seed` axis (the
/// base under other seeds), the largest change among those runs is the scatter of one
/// realisation, and a change counts only beyond it (a mode change only where every seed keeps
/// the base's mode). Empty when the base did not finish.
pub fn ablation_table(done: &[Run], quantities: &[Quantity]) -> String {
    let by_key = |key: &str| quantities.iter().find(|q| q.key == key);
    let base_of = |t: &Run| done.iter().position(|o| o.is_base() && o.label == t.label);
    // Per block label and quantity: the largest change among the seed runs.
    let scatter = |t: &Run, key: &str, how: &Change| -> f64 {
        let Some(q) = by_key(key) else { return 0.0 };
        done.iter()
            .enumerate()
            .filter(|(_, o)| is_seed(o) && o.label == t.label)
            .filter_map(|(k, o)| {
                let b = base_of(o)?;
                let (x0, x) = (q.scaled(b)?, q.scaled(k)?);
                how.of(x0, x).1.filter(|c| c.is_finite())
            })
            .fold(0.0, f64::max)
    };
    let seeds_keep_mode = |t: &Run| -> bool {
        let Some(q) = by_key("strain_bands") else {
            return true;
        };
        done.iter().enumerate().all(|(k, o)| {
            !(is_seed(o) && o.label == t.label)
                || base_of(o).is_some_and(|b| mode_of(q, b) == mode_of(q, k))
        })
    };
    let mut md = String::new();
    let seeded = done.iter().any(is_seed);
    let _ = writeln!(
        md,
        "\n## Change against the base\n\nEach run changes one thing; the cells give its \
         change against the base run `0000-base` (relative for moduli, stresses, counts and \
         time; a difference for ν, the onset in points of the peak and the band angle). \
         *Moves* lists what changes by more than 5% (and 20 cracks), 0.02 in ν, 5 points in \
         the onset, 10° in the band angle, or a different strain-band mode.{}\n",
        if seeded {
            " The `seed` runs are the base under other seeds: the largest change among them is \
             the scatter of one realisation, and a change counts as moved only beyond it (a \
             mode change only where every seed keeps the base's mode); the last row gives \
             those thresholds."
        } else {
            ""
        }
    );
    let shown: Vec<&(&str, &str, Change)> = ABLATION
        .iter()
        .filter(|(k, _, _)| by_key(k).is_some())
        .collect();
    let cols: Vec<&str> = shown.iter().map(|(_, t, _)| *t).collect();
    let _ = writeln!(md, "| run | change | {} | mode | moves |", cols.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(cols.len() + 4));
    let mut any = false;
    for (k, t) in done.iter().enumerate() {
        let Some(b) = base_of(t) else { continue };
        if b == k {
            continue;
        }
        any = true;
        let seed = is_seed(t);
        let change: Vec<String> = t
            .variant
            .overrides
            .iter()
            .zip(&t.variant.choice)
            .filter(|(_, c)| c.is_some())
            .map(|((n, v), _)| format!("`{n}={}`", md_cell(v)))
            .collect();
        let mut cells = Vec::new();
        let mut moves = Vec::new();
        for (key, title, how) in &shown {
            let q = by_key(key).expect("shown quantities exist");
            let finite = |i: usize| q.scaled(i).filter(|x| x.is_finite());
            let (Some(x0), Some(x)) = (finite(b), finite(k)) else {
                cells.push("–".to_string());
                continue;
            };
            let (cell, size) = how.of(x0, x);
            cells.push(cell);
            let band = if seed { 0.0 } else { scatter(t, key, how) };
            if !seed && *key != "wall_s" && how.moved(size, x0, x, band) {
                moves.push(*title);
            }
        }
        let mode = by_key("strain_bands").map(|q| (mode_of(q, b), mode_of(q, k)));
        let mode_cell = match mode {
            Some((m0, m)) if m0 != m => {
                if !seed && seeds_keep_mode(t) {
                    moves.push("mode");
                }
                format!("{} → {}", md_cell(&m0), md_cell(&m))
            }
            Some(_) => "same".into(),
            None => "–".into(),
        };
        let label = t.label.map(|l| format!("{l}: ")).unwrap_or_default();
        let verdict = if seed {
            "(seed scatter)".to_string()
        } else if moves.is_empty() {
            "nothing".to_string()
        } else {
            moves.join(", ")
        };
        let _ = writeln!(
            md,
            "| {} | {label}{} | {} | {mode_cell} | {verdict} |",
            t.variant.index,
            change.join(", "),
            cells.join(" | "),
        );
    }
    if seeded {
        // The thresholds in force for the first block's runs (every block's, for a scene).
        if let Some(t) = done.iter().find(|t| !t.is_base() && !is_seed(t)) {
            let cells: Vec<String> = shown
                .iter()
                .map(|(key, _, how)| {
                    let band = scatter(t, key, how);
                    match how {
                        Change::Relative { moved, .. } => {
                            format!("{:.1}%", 100.0 * moved.max(band))
                        }
                        Change::Absolute { moved, unit } => {
                            format!("{:.3}{unit}", moved.max(band)).replace(".000", "")
                        }
                    }
                })
                .collect();
            let _ = writeln!(
                md,
                "| | *threshold (seed scatter or the fixed one)* | {} | {} | |",
                cells.join(" | "),
                if seeds_keep_mode(t) {
                    "kept"
                } else {
                    "changes"
                }
            );
        }
    }
    if any {
        md
    } else {
        String::new()
    }
}

/// One run of a knob's curve in the accuracy–cost section.
struct Point {
    /// Run number.
    index: usize,
    /// The knob's value (`base` for the base run).
    value: String,
    /// Wall time and CPU time (s) and particle-steps (particles × steps).
    wall_s: f64,
    cpu_s: Option<f64>,
    particle_steps: f64,
    /// E (GPa), peak σ1 (MPa), band angle (°) and their errors against the reference
    /// (relative, %, for E and the peak; absolute, °, for the angle).
    e: Option<f64>,
    peak: Option<f64>,
    angle: Option<f64>,
    e_err: Option<f64>,
    peak_err: Option<f64>,
    angle_err: Option<f64>,
    /// Not dominated within its knob in (wall time, peak error).
    pareto: bool,
}

/// Target accuracies (relative error of E and of the peak, %) of the guide table.
const TARGETS: [f64; 4] = [1.0, 2.0, 5.0, 10.0];

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// The `Accuracy and cost` section of an `accuracy_cost` study and its Pareto figure
/// (`figures/accuracy_cost.png|svg`): per knob (axis), the base run and the runs of each of
/// its values, each with its error against the knob's last value (the reference). `flat`
/// holds each finished run's `summary.<path>` scalars (for `particles` and `steps`).
pub fn accuracy_cost(
    dir: &Path,
    s: &Study,
    done: &[Run],
    quantities: &[Quantity],
    flat: &[Vec<(String, String)>],
    warnings: &mut Vec<String>,
) -> (String, Vec<PathBuf>) {
    let q = |key: &str, k: usize| {
        quantities
            .iter()
            .find(|q| q.key == key)
            .and_then(|q| q.scaled(k))
            .filter(|x| x.is_finite())
    };
    let summary = |k: usize, key: &str| {
        flat[k]
            .iter()
            .find(|(n, _)| n == key)
            .and_then(|(_, v)| v.parse::<f64>().ok())
    };
    let base = done.iter().position(Run::is_base);
    // The cost: CPU time where every run reports it (other load on the machine does not
    // inflate it), else wall time.
    let by_cpu = (0..done.len()).all(|k| q("cpu_s", k).is_some());
    let cost = |p: &Point| {
        if by_cpu {
            p.cpu_s.unwrap_or(f64::NAN)
        } else {
            p.wall_s
        }
    };
    let cost_name = if by_cpu { "CPU time" } else { "wall time" };
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Accuracy and cost\n\nEach knob's values run from the cheapest to the most \
         accurate; every run's error is against the knob's last value (the reference), the \
         base run belonging to every knob at its own setting. E and peak σ1 errors are \
         relative (%), the band-angle error absolute (°). The cost is the {cost_name} \
         (CPU time where every run reports it: other load on the machine does not inflate \
         it). *Pareto*: no other run of the knob is both cheaper and closer in peak σ1. \
         Particle-steps = particles × steps.\n"
    );
    let _ = writeln!(
        md,
        "| knob | value | run | wall time (s) | CPU time (s) | particle-steps | E (GPa) | \
         E error (%) | peak σ1 (MPa) | peak error (%) | band angle (°) | angle error (°) | \
         Pareto |"
    );
    let _ = writeln!(md, "|{}", "---|".repeat(13));
    let mut knobs: Vec<(String, Vec<Point>)> = Vec::new();
    for (a, axis) in s.axes.iter().enumerate() {
        let last = axis.len() - 1;
        let members: Vec<usize> = (0..done.len())
            .filter(|&k| {
                let c = &done[k].variant.choice;
                c[a].is_some() || Some(k) == base
            })
            .collect();
        let Some(r) = members
            .iter()
            .copied()
            .find(|&k| done[k].variant.choice[a] == Some(last))
        else {
            warnings.push(format!(
                "accuracy and cost: knob `{}` has no finished reference run (its last value {})",
                axis.key(),
                axis.value_text(last)
            ));
            continue;
        };
        let rel = |x: Option<f64>, x0: Option<f64>| match (x, x0) {
            (Some(x), Some(x0)) if x0 != 0.0 => Some(100.0 * (x - x0).abs() / x0.abs()),
            _ => None,
        };
        let mut pts: Vec<Point> = members
            .iter()
            .map(|&k| {
                let (e, peak, angle) = (
                    q("E_GPa", k),
                    q("peak_sigma1_MPa", k),
                    q("band_angle_deg", k),
                );
                let angle_err = match (angle, q("band_angle_deg", r)) {
                    (Some(x), Some(x0)) => Some((x - x0).abs()),
                    _ => None,
                };
                Point {
                    index: done[k].variant.index,
                    value: done[k].variant.choice[a]
                        .map_or_else(|| "base".into(), |c| axis.value_text(c)),
                    wall_s: q("wall_s", k).unwrap_or(f64::NAN),
                    cpu_s: q("cpu_s", k),
                    particle_steps: summary(k, "summary.particles").unwrap_or(f64::NAN)
                        * summary(k, "summary.steps").unwrap_or(f64::NAN),
                    e,
                    peak,
                    angle,
                    e_err: rel(e, q("E_GPa", r)),
                    peak_err: rel(peak, q("peak_sigma1_MPa", r)),
                    angle_err,
                    pareto: false,
                }
            })
            .collect();
        pts.sort_by(|u, v| cost(u).total_cmp(&cost(v)));
        for i in 0..pts.len() {
            let (w, p) = (cost(&pts[i]), pts[i].peak_err.unwrap_or(f64::INFINITY));
            pts[i].pareto = !pts.iter().enumerate().any(|(j, o)| {
                let pe = o.peak_err.unwrap_or(f64::INFINITY);
                j != i && cost(o) <= w && pe <= p && (cost(o) < w || pe < p)
            });
        }
        for p in &pts {
            let _ = writeln!(
                md,
                "| `{}` | `{}` | {} | {:.1} | {} | {:.3e} | {} | {} | {} | {} | {} | {} | {} |",
                axis.key(),
                md_cell(&p.value),
                p.index,
                p.wall_s,
                fmt(p.cpu_s, 1),
                p.particle_steps,
                fmt(p.e, 2),
                fmt(p.e_err, 2),
                fmt(p.peak, 2),
                fmt(p.peak_err, 2),
                fmt(p.angle, 0),
                fmt(p.angle_err, 0),
                if p.pareto { "yes" } else { "" }
            );
        }
        knobs.push((axis.key(), pts));
    }
    if knobs.is_empty() {
        return (String::new(), Vec::new());
    }
    // The guide: per target, the cheapest run of each knob within it in both E and peak.
    let _ = writeln!(
        md,
        "\n### Cheapest setting per target accuracy\n\nFor each target (relative error of \
         both E and peak σ1 against the knob's reference, the other knobs as in the base), the \
         cheapest value of each knob that meets it and its {cost_name}; `–`: only the \
         reference itself.\n"
    );
    let _ = writeln!(
        md,
        "| target | {} |",
        knobs
            .iter()
            .map(|(k, _)| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(md, "|{}", "---|".repeat(knobs.len() + 1));
    for t in TARGETS {
        let cells: Vec<String> = knobs
            .iter()
            .map(|(_, pts)| {
                pts.iter()
                    .find(|p| p.e_err.is_some_and(|x| x <= t) && p.peak_err.is_some_and(|x| x <= t))
                    .filter(|p| p.e_err != Some(0.0) || p.peak_err != Some(0.0))
                    .map_or("–".into(), |p| {
                        format!("`{}` ({:.0} s)", md_cell(&p.value), cost(p))
                    })
            })
            .collect();
        let _ = writeln!(md, "| ≤ {t}% | {} |", cells.join(" | "));
    }
    // The Pareto figure: error against wall time, one series per knob.
    let panel = |metric: &str, f: fn(&Point) -> Option<f64>| SweepPanel {
        metric: metric.to_string(),
        series: knobs
            .iter()
            .map(|(k, pts)| {
                let s = pts
                    .iter()
                    .filter_map(|p| f(p).map(|y| (cost(p), y)))
                    .collect();
                (k.clone(), s)
            })
            .collect(),
    };
    let panels = [
        panel("peak σ1 error (%)", |p| p.peak_err),
        panel("E error (%)", |p| p.e_err),
        panel("band angle error (°)", |p| p.angle_err),
    ];
    let title = format!("{}: error against {cost_name}, one curve per knob", s.name);
    let figures = match pareto_figure(
        &dir.join("figures").join("accuracy_cost"),
        &title,
        &format!("{cost_name} (s)"),
        &panels,
    ) {
        Ok(f) => f,
        Err(e) => {
            warnings.push(format!("accuracy–cost figure: {e}"));
            Vec::new()
        }
    };
    (md, figures)
}

#[cfg(test)]
mod tests {
    use super::*;
    use saxum_core::scene::study::parse_study;

    fn study(axes: &str) -> Study {
        let text = format!(
            "Study(name: \"t\", base: \"b.ron\", combine: OneAtATime, accuracy_cost: true, \
             axes: [{axes}])"
        );
        parse_study(&text, "t.ron").unwrap()
    }

    fn quantity(key: &'static str, xs: &[f64]) -> Quantity {
        Quantity {
            name: key.into(),
            key,
            scale: 1.0,
            text: xs.iter().map(|x| x.to_string()).collect(),
            numbers: xs.iter().map(|&x| Some(x)).collect(),
        }
    }

    fn row<'a>(md: &'a str, run: &str) -> &'a str {
        md.lines()
            .find(|l| l.starts_with(&format!("| {run} |")))
            .unwrap_or_else(|| panic!("no row {run} in\n{md}"))
    }

    #[test]
    fn the_ablation_table_names_what_each_change_moves_beyond_the_seed_scatter() {
        let s = study(
            r#"Set(path: "method.young", values: ["1e10", "2e10"]),
               Set(path: "seed", values: ["2"])"#,
        );
        let vs = s.variants();
        let runs: Vec<Run> = vs
            .iter()
            .map(|v| Run {
                variant: v,
                label: None,
            })
            .collect();
        let mut bands = quantity("strain_bands", &[0.0; 4]);
        bands.text = vec![
            "axial splitting (2°)".into(),
            "axial splitting (4°)".into(),
            "single shear band (60°)".into(),
            "axial splitting (3°)".into(),
        ];
        bands.numbers = vec![None; 4];
        let q = vec![
            quantity("E_GPa", &[10.0, 10.2, 12.0, 10.1]),
            quantity("peak_sigma1_MPa", &[100.0, 130.0, 101.0, 135.0]),
            quantity("cracks_shear", &[10.0, 20.0, 10.0, 10.0]),
            bands,
        ];
        let md = ablation_table(&runs, &q);
        // Run 1: peak +30% is within the seed's +35%; E +2% and 10 more shear cracks (+100%,
        // under 20) do not count either.
        let r1 = row(&md, "1");
        assert!(
            r1.contains("+30.0%") && r1.ends_with("| same | nothing |"),
            "{r1}"
        );
        // Run 2: E +20% is beyond the 5% threshold (the seed moved E 1%); the seed keeps the
        // mode, so the mode change counts.
        let r2 = row(&md, "2");
        assert!(r2.contains("+20.0%"), "{r2}");
        assert!(r2.ends_with("| E, mode |"), "{r2}");
        assert!(row(&md, "3").ends_with("| (seed scatter) |"), "{md}");
        let th = md.lines().find(|l| l.contains("*threshold")).unwrap();
        assert!(
            th.contains("| 5.0% | 35.0% |") && th.ends_with("| kept | |"),
            "{th}"
        );
        assert!(!md.contains("| 0 |"), "the base has no row:\n{md}");
        // Without the seed run the peak's +30% moves.
        let md = ablation_table(&runs[..3], &q);
        assert!(row(&md, "1").ends_with("| same | peak |"), "{md}");
    }

    #[test]
    fn accuracy_is_measured_against_each_knobs_last_value_and_the_guide_picks_the_cheapest() {
        let s = study(
            r#"Set(path: "specimen.count", values: ["4000", "8000"]),
               Set(path: "method.timestep_safety", values: ["0.25"])"#,
        );
        let vs = s.variants();
        assert_eq!(vs.len(), 4);
        let runs: Vec<Run> = vs
            .iter()
            .map(|v| Run {
                variant: v,
                label: None,
            })
            .collect();
        let q = vec![
            quantity("E_GPa", &[14.0, 14.5, 15.0, 14.0]),
            quantity("peak_sigma1_MPa", &[90.0, 95.0, 100.0, 90.9]),
            quantity("band_angle_deg", &[20.0, 25.0, 30.0, 20.0]),
            quantity("wall_s", &[10.0, 25.0, 80.0, 20.0]),
        ];
        let flat: Vec<Vec<(String, String)>> = [2000.0, 4000.0, 8000.0, 2000.0]
            .iter()
            .map(|n| {
                vec![
                    ("summary.particles".to_string(), n.to_string()),
                    ("summary.steps".to_string(), "100".to_string()),
                ]
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("saxum-acc-{}", std::process::id()));
        let mut warnings = Vec::new();
        let (md, figs) = accuracy_cost(&dir, &s, &runs, &q, &flat, &mut warnings);
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(figs.len(), 2, "PNG and SVG");
        // Resolution: the base is 10% low in the peak, 4000 spheres 5%; angle errors 10°, 5°.
        let base = md
            .lines()
            .find(|l| l.starts_with("| `specimen.count` | `base` |"))
            .unwrap();
        assert!(
            base.contains("| 2.000e5 |") && base.contains("| 10.00 |"),
            "{base}"
        );
        assert!(
            base.contains("| 6.67 |") && base.contains("| 10 |"),
            "{base}"
        );
        let r1 = md.lines().find(|l| l.contains("| `4000` | 1 |")).unwrap();
        assert!(r1.contains("| 5.00 |") && r1.contains("| 3.33 |"), "{r1}");
        // Time step: the base is 1% low against safety 0.25, E identical.
        let dt = md
            .lines()
            .find(|l| l.starts_with("| `method.timestep_safety` | `base` |"))
            .unwrap();
        assert!(dt.contains("| 0.99 |") && dt.contains("| 0.00 |"), "{dt}");
        // The guide: within 5%, 4000 spheres for the resolution, the base for the time step.
        let g5 = md.lines().find(|l| l.starts_with("| ≤ 5% |")).unwrap();
        assert_eq!(g5, "| ≤ 5% | `4000` (25 s) | `base` (10 s) |");
        let g1 = md.lines().find(|l| l.starts_with("| ≤ 1% |")).unwrap();
        assert_eq!(g1, "| ≤ 1% | – | `base` (10 s) |");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
