//! Results of finished run folders read back, and the quantities that `saxum compare` and
//! `saxum sweep` tabulate for each run: the elastic constants and strengths of the curve
//! analysis (E, ν, peak, σci, σcd), cracks by mode, the localization onset and band pattern,
//! and the run's cost (steps, wall time, particle-steps/s, peak memory) from `summary.json`.

use saxum_analysis::curve::CurveAnalysis;
use saxum_analysis::report::{report_with, ReportOptions, ReportSummary};
use saxum_core::record::{read_curve, CurveRow};
use serde_json::Value;
use std::path::PathBuf;

/// A run to read back: its folder, label and how its process ended.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// Label.
    pub label: String,
    /// Run folder.
    pub dir: PathBuf,
    /// Exit status of its process (0 = success).
    pub status: i32,
    /// Wall time of its process (s).
    pub wall_s: f64,
}

/// One tabulated quantity: its name with the unit of its text, a plain key with the unit of
/// its value (`E_GPa`, for CSV columns and plots), the factor from the SI number to that
/// unit, and per run the text and the SI number (None where it is not a number or missing).
#[derive(Debug, Clone)]
pub struct Quantity {
    /// Name as the reports write it (`E (GPa)`).
    pub name: String,
    /// ASCII key with the unit of the scaled value (`E_GPa`).
    pub key: &'static str,
    /// Factor from [`Quantity::numbers`] to the unit of the key.
    pub scale: f64,
    /// Per run, the value as written in reports.
    pub text: Vec<String>,
    /// Per run, the value in SI units (percentages and counts as such).
    pub numbers: Vec<Option<f64>>,
}

impl Quantity {
    /// Run `k`'s value in the unit of the key, when a number.
    pub fn scaled(&self, k: usize) -> Option<f64> {
        self.numbers[k].map(|x| x * self.scale)
    }
}

/// One run's results read back from its folder.
pub struct Loaded {
    /// Label.
    pub label: String,
    /// `curve.csv` rows (empty when missing).
    pub rows: Vec<CurveRow>,
    /// `summary.json` (Null when missing).
    pub summary: Value,
    /// The run's analysis (without figures), when it could be made.
    pub report: Option<ReportSummary>,
    /// Wall time (s).
    pub wall_s: f64,
    /// Exit status.
    pub status: i32,
}

/// Reads a run folder back; what cannot be read is missing from the result, and the
/// analysis' warnings and failure go to `warnings`.
pub fn load_run(o: &RunOutcome, warnings: &mut Vec<String>) -> Loaded {
    let rows = std::fs::read_to_string(o.dir.join("curve.csv"))
        .ok()
        .and_then(|t| read_curve(&t).ok())
        .unwrap_or_default();
    let summary = std::fs::read_to_string(o.dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let report = match report_with(
        &o.dir,
        &ReportOptions {
            no_figures: true,
            ..Default::default()
        },
    ) {
        Ok(r) => {
            warnings.extend(r.warnings.iter().map(|w| format!("{}: {w}", o.label)));
            Some(r)
        }
        Err(e) => {
            warnings.push(format!("{}: no analysis: {e}", o.label));
            None
        }
    };
    Loaded {
        label: o.label.clone(),
        rows,
        summary,
        report,
        wall_s: o.wall_s,
        status: o.status,
    }
}

fn mpa(x: f64) -> String {
    format!("{:.2}", x / 1e6)
}

/// Relative difference of `b` from `a` in percent, as text.
pub fn rel(a: f64, b: f64) -> String {
    if a.is_finite() && b.is_finite() && a.abs() > 0.0 {
        format!("{:+.1}%", 100.0 * (b - a) / a)
    } else {
        "—".into()
    }
}

/// The run's curve analysis.
pub fn curve(r: &Loaded) -> Option<&CurveAnalysis> {
    r.report.as_ref().and_then(|x| x.curve.as_ref())
}

/// The run's localization summary.
pub fn loc(r: &Loaded) -> Option<&saxum_analysis::report::LocalizationSummary> {
    r.report.as_ref().and_then(|x| x.localization.as_ref())
}

/// The quantities of the runs, in report order.
pub fn table(runs: &[Loaded]) -> Vec<Quantity> {
    let num = |v: &Value, k: &[&str]| -> Option<f64> {
        let mut x = v;
        for s in k {
            x = x.get(s)?;
        }
        x.as_f64()
    };
    let mut t: Vec<Quantity> = Vec::new();
    let mut row = |name: &str,
                   key: &'static str,
                   scale: f64,
                   f: &dyn Fn(&Loaded) -> (String, Option<f64>)| {
        let (text, numbers): (Vec<String>, Vec<Option<f64>>) = runs.iter().map(f).unzip();
        t.push(Quantity {
            name: name.to_string(),
            key,
            scale,
            text,
            numbers,
        });
    };
    let opt = |x: Option<f64>, f: &dyn Fn(f64) -> String| (x.map(f).unwrap_or("—".into()), x);
    row("method", "method", 1.0, &|r| {
        (
            r.summary["method"].as_str().unwrap_or("?").to_string(),
            None,
        )
    });
    row("particles", "particles", 1.0, &|r| {
        let x = num(&r.summary, &["particles"]);
        opt(x, &|x| format!("{x:.0}"))
    });
    row("E (GPa)", "E_GPa", 1e-9, &|r| {
        opt(curve(r).map(|c| c.young_modulus), &|x| {
            format!("{:.2}", x / 1e9)
        })
    });
    row("ν", "nu", 1.0, &|r| {
        opt(curve(r).map(|c| c.poisson_ratio), &|x| format!("{x:.3}"))
    });
    row("peak σ1 (MPa)", "peak_sigma1_MPa", 1e-6, &|r| {
        opt(curve(r).map(|c| c.peak.stress + c.confining), &mpa)
    });
    row("peak σ1 − σ3 (MPa)", "peak_deviator_MPa", 1e-6, &|r| {
        opt(curve(r).map(|c| c.peak.stress), &mpa)
    });
    row("ε1 at the peak (%)", "eps1_peak_pct", 1.0, &|r| {
        opt(curve(r).map(|c| 100.0 * c.peak.eps1), &|x| {
            format!("{x:.3}")
        })
    });
    let point = |p: Option<saxum_analysis::curve::CurvePoint>| match p {
        Some(p) => (
            format!("{} ({:.0}%)", mpa(p.stress), 100.0 * p.frac_of_peak),
            Some(p.stress),
        ),
        None => ("—".into(), None),
    };
    row("σci, MPa (% of peak)", "sigma_ci_MPa", 1e-6, &|r| {
        point(curve(r).and_then(|c| c.sigma_ci))
    });
    row("σcd, MPa (% of peak)", "sigma_cd_MPa", 1e-6, &|r| {
        point(curve(r).and_then(|c| c.sigma_cd))
    });
    for (name, key) in [
        ("cracks: tensile (mode I)", "cracks_tensile"),
        ("cracks: shear (mode II)", "cracks_shear"),
    ] {
        row(name, key, 1.0, &|r| {
            let x = curve(r).map(|c| match key {
                "cracks_tensile" => c.total_cracks.tensile as f64,
                _ => c.total_cracks.shear as f64,
            });
            opt(x, &|x| format!("{x:.0}"))
        });
    }
    row(
        "cracks before the peak",
        "cracks_before_peak_pct",
        1.0,
        &|r| {
            opt(curve(r).map(|c| 100.0 * c.share_before_peak), &|x| {
                format!("{x:.1}%")
            })
        },
    );
    row(
        "localization onset (% of peak)",
        "onset_pct_of_peak",
        1.0,
        &|r| match loc(r) {
            Some(l) => match l.onset_percent_of_peak {
                Some(p) => (format!("{p:.1}"), Some(p)),
                None => ("not before the peak".into(), None),
            },
            None => ("— (no snapshots)".into(), None),
        },
    );
    let bands = |b: &saxum_analysis::localization::BandAnalysis| -> String {
        let angles: Vec<String> = b
            .bands
            .iter()
            .map(|x| format!("{:.0}°", x.angle_to_sigma1_deg))
            .collect();
        if angles.is_empty() {
            b.mode.label().to_string()
        } else {
            format!("{} ({})", b.mode.label(), angles.join(", "))
        }
    };
    row(
        "strain bands: mode (angles to σ1)",
        "strain_bands",
        1.0,
        &|r| match loc(r) {
            Some(l) => (bands(&l.final_bands), None),
            None => ("—".into(), None),
        },
    );
    row("band angle to σ1 (°)", "band_angle_deg", 1.0, &|r| {
        let a = loc(r)
            .and_then(|l| l.final_bands.bands.first())
            .map(|x| x.angle_to_sigma1_deg);
        opt(a, &|x| format!("{x:.0}"))
    });
    row(
        "damage bands: mode (angles to σ1)",
        "damage_bands",
        1.0,
        &|r| match loc(r).and_then(|l| l.damage_bands.as_ref()) {
            Some(b) => (bands(b), None),
            None => ("—".into(), None),
        },
    );
    row("stop", "stop", 1.0, &|r| {
        (r.summary["stop"].as_str().unwrap_or("?").to_string(), None)
    });
    row("steps", "steps", 1.0, &|r| {
        opt(num(&r.summary, &["steps"]), &|x| format!("{x:.0}"))
    });
    row("dt (s)", "dt_s", 1.0, &|r| {
        opt(num(&r.summary, &["dt"]), &|x| format!("{x:.3e}"))
    });
    row("wall time (s)", "wall_s", 1.0, &|r| {
        (format!("{:.1}", r.wall_s), Some(r.wall_s))
    });
    row("CPU time (s)", "cpu_s", 1.0, &|r| {
        opt(num(&r.summary, &["performance", "cpu_s"]), &|x| {
            format!("{x:.1}")
        })
    });
    row("particle-steps/s", "particle_steps_per_s", 1.0, &|r| {
        opt(
            num(&r.summary, &["performance", "particle_steps_per_s"]),
            &|x| format!("{:.3e}", x),
        )
    });
    row("threads", "threads", 1.0, &|r| {
        opt(num(&r.summary, &["performance", "threads"]), &|x| {
            format!("{x:.0}")
        })
    });
    row("peak memory (MB)", "peak_memory_MB", 1.0, &|r| {
        opt(
            num(&r.summary, &["performance", "peak_memory_bytes"]).map(|b| b / 1e6),
            &|x| format!("{x:.1}"),
        )
    });
    row("exit status", "exit_status", 1.0, &|r| {
        (r.status.to_string(), None)
    });
    t
}
