//! The run report: `saxum report RUNDIR` and the end of every run.
//!
//! Reads from the run folder `curve.csv` (required), `cracks.csv`, `summary.json` and the
//! snapshots `vtu/particles.pvd` (all optional), then
//! 1. analyses the curve ([`crate::curve`]);
//! 2. computes, for each pair of consecutive particle snapshots after the start of loading, the
//!    incremental deviatoric strain ([`crate::strain`], neighbour radius 3 × mean radius,
//!    Gaussian weights) and its concentration index; the onset of localization follows the rule
//!    of [`crate::localization`] (seed 001 computes such fields every 10,000 iterations: the
//!    snapshot interval of the run plays that role). Only interior particles count: those
//!    whose reference position lies at least one strain radius inside the reference bounding
//!    box (surface particles have one-sided neighbourhoods and spall off dynamically);
//! 3. fits bands and classifies the failure mode on the cumulative deviatoric strain from the
//!    first loading snapshot to the last one ("final" pattern, as seed 001 reports the final
//!    band orientation), on the incremental field at the onset frame, and on the damage field
//!    of the last snapshot when it has one (GPD);
//! 4. writes `figures/*.png|svg`, `report.md`, and merges its results into `analysis.json`
//!    (keys `curve`, `localization`, `report`; other keys are kept), all atomically.
//!
//! Missing optional inputs give warnings (in the summary and in `report.md`), not errors.

use saxum_core::crack::CrackEvent;
use saxum_core::io::write_atomic;
use saxum_core::record::{read_cracks, read_curve, CurveRow};
use saxum_core::Vec3;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::curve::{analyze_curve, CurveAnalysis, CurveOptions};
use crate::localization::{
    concentration_index, fit_bands, localization_onset, BandAnalysis, BandOptions, IndexFrame,
    LocalizationOnset, OnsetOptions,
};
use crate::plot;
use crate::strain::{displacement_gradient, incremental_strain, StrainOptions};
use crate::vtu::{read_pvd, read_vtu};
use crate::AnalysisError;

/// Options of [`report_with`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReportOptions {
    /// Curve analysis options.
    pub curve: CurveOptions,
    /// Onset rule options.
    pub onset: OnsetOptions,
    /// Band options (`half_width` None = the strain neighbour radius).
    pub bands: BandOptions,
    /// Strain neighbour radius (m); None = 3 × mean particle radius.
    pub strain_radius: Option<f64>,
    /// Skip figures (faster, for tests of the numbers only).
    pub no_figures: bool,
}

/// Localization results over the snapshots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalizationSummary {
    /// Snapshots read.
    pub snapshots: usize,
    /// Strain neighbour radius used (m).
    pub strain_radius: f64,
    /// Index series and onset.
    pub onset: LocalizationOnset,
    /// Onset stress in % of peak, if localized before the peak.
    pub onset_percent_of_peak: Option<f64>,
    /// Bands of the cumulative deviatoric strain (first loading snapshot → last).
    pub final_bands: BandAnalysis,
    /// Bands of the incremental field at the onset frame.
    pub onset_bands: Option<BandAnalysis>,
    /// Concentration index of the damage field of the last snapshot, if any.
    pub damage_index: Option<f64>,
    /// Bands of the damage field of the last snapshot, if any.
    pub damage_bands: Option<BandAnalysis>,
}

/// What [`report`] produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportSummary {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Curve analysis (None when it failed: see `warnings`).
    pub curve: Option<CurveAnalysis>,
    /// Localization (None without snapshots).
    pub localization: Option<LocalizationSummary>,
    /// Figures written.
    pub figures: Vec<PathBuf>,
    /// `report.md`.
    pub report_md: PathBuf,
    /// `analysis.json`.
    pub analysis_json: PathBuf,
    /// Problems met on the way.
    pub warnings: Vec<String>,
    /// The mid-plane fields behind the map figures (not written to `analysis.json`).
    #[serde(skip)]
    pub maps: Vec<FieldMap>,
}

/// A scalar field on the particles and the mid-plane it is drawn on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FieldMap {
    /// Figure name: `strain_final_midplane`, `strain_onset_midplane`, `damage_midplane`
    /// (normal to σ3) or `damage_midplane_s1s3` (normal to σ2).
    pub name: String,
    /// What the field is, with its steps.
    pub title: String,
    /// Particle positions the field is drawn at (m).
    pub pos: Vec<Vec3>,
    /// Particle radii (m).
    pub radius: Vec<f64>,
    /// Field values (NaN: not computed, e.g. surface particles for strains).
    pub values: Vec<f64>,
    /// Axis normal to the drawn plane.
    pub normal: usize,
    /// Vertical axis of the map (σ1's axis).
    pub v_axis: usize,
}

impl FieldMap {
    /// The particles within 1.5 mean radii of the mid-plane (5% of the extent without radii),
    /// projected on it.
    pub fn section(&self) -> plot::MidplaneMap {
        let (lo, hi) = bbox(&self.pos);
        let n = self.normal;
        let mid = 0.5 * (lo[n] + hi[n]);
        let mean_r = if self.radius.is_empty() {
            0.0
        } else {
            self.radius.iter().sum::<f64>() / self.radius.len() as f64
        };
        let half = if mean_r > 0.0 {
            1.5 * mean_r
        } else {
            0.05 * (hi[n] - lo[n])
        };
        plot::midplane_section(
            &self.pos,
            &self.radius,
            &self.values,
            n,
            self.v_axis,
            mid,
            half,
        )
    }

    /// The mid-plane coordinate (m).
    pub fn plane(&self) -> f64 {
        let (lo, hi) = bbox(&self.pos);
        0.5 * (lo[self.normal] + hi[self.normal])
    }
}

/// Writes the report of a run folder with default options.
pub fn report(run_dir: &Path) -> Result<ReportSummary, AnalysisError> {
    report_with(run_dir, &ReportOptions::default())
}

/// A mid-plane map to draw: figure name, title, positions, radii, values.
/// A mid-plane map to draw: figure name, title, positions, radii, values, and the axis
/// normal to the plane (None: σ3's axis).
type MapJob = (String, String, Vec<Vec3>, Vec<f64>, Vec<f64>, Option<usize>);

struct Frame {
    step: u64,
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    damage: Option<Vec<f64>>,
}

fn load_frames(run_dir: &Path, warnings: &mut Vec<String>) -> Vec<Frame> {
    let pvd = run_dir.join("vtu").join("particles.pvd");
    if !pvd.exists() {
        warnings.push("no vtu/particles.pvd: no strain fields or localization".into());
        return Vec::new();
    }
    let entries = match read_pvd(&pvd) {
        Ok(e) => e,
        Err(e) => {
            warnings.push(e.to_string());
            return Vec::new();
        }
    };
    let mut frames: Vec<Frame> = Vec::new();
    for en in entries {
        let path = pvd.parent().unwrap_or(Path::new(".")).join(&en.file);
        let Some(step) = crate::vtu::step_of_file(&en.file) else {
            warnings.push(format!("{}: no step in the file name, skipped", en.file));
            continue;
        };
        match read_vtu(&path) {
            Ok(d) => {
                let ids = d.ids();
                let mut order: Vec<usize> = (0..d.n_points).collect();
                order.sort_by_key(|&i| ids[i]);
                let pick = |v: &[f64]| order.iter().map(|&i| v[i]).collect::<Vec<f64>>();
                let pos = order.iter().map(|&i| d.points[i]).collect();
                let radius = d.scalar("radius").map(pick).unwrap_or_default();
                let damage = d.scalar("damage").map(pick);
                if let Some(f0) = frames.first() {
                    if f0.pos.len() != d.n_points {
                        warnings.push(format!(
                            "{}: {} points, first frame {}; skipped",
                            en.file,
                            d.n_points,
                            f0.pos.len()
                        ));
                        continue;
                    }
                }
                frames.push(Frame {
                    step,
                    pos,
                    radius,
                    damage,
                });
            }
            Err(e) => warnings.push(format!("{e}; skipped")),
        }
    }
    frames.sort_by_key(|f| f.step);
    frames
}

/// Loading stress q at a step (nearest loading row).
fn stress_at(rows: &[CurveRow], sign: f64, step: u64) -> f64 {
    let k = rows.partition_point(|r| r.step < step);
    let cand = [k.saturating_sub(1), k.min(rows.len() - 1)];
    let i = *cand
        .iter()
        .min_by_key(|&&i| rows[i].step.abs_diff(step))
        .unwrap();
    sign * rows[i].deviatoric()
}

fn axis_vec(k: usize) -> Vec3 {
    let mut v = Vec3::zeros();
    v[k.min(2)] = 1.0;
    v
}

/// Writes the report of a run folder (see the module docs).
pub fn report_with(run_dir: &Path, opts: &ReportOptions) -> Result<ReportSummary, AnalysisError> {
    let mut warnings = Vec::new();
    let curve_path = run_dir.join("curve.csv");
    let text =
        std::fs::read_to_string(&curve_path).map_err(|e| AnalysisError::io(&curve_path, e))?;
    let rows = read_curve(&text).map_err(|m| AnalysisError::parse(&curve_path, m))?;
    let cracks_path = run_dir.join("cracks.csv");
    let cracks: Vec<CrackEvent> = match std::fs::read_to_string(&cracks_path) {
        Ok(t) => read_cracks(&t).map_err(|m| AnalysisError::parse(&cracks_path, m))?,
        Err(_) => {
            warnings.push("no cracks.csv: crack counts from curve.csv".into());
            Vec::new()
        }
    };
    let summary: Option<serde_json::Value> = std::fs::read_to_string(run_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let run_name = run_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let method = summary
        .as_ref()
        .and_then(|s| s.get("method"))
        .and_then(|m| m.as_str())
        .map(|s| s.to_uppercase());
    let title_of = |what: &str| match &method {
        Some(m) => format!("{run_name} ({m}): {what}"),
        None => format!("{run_name}: {what}"),
    };

    let curve = match analyze_curve(&rows, &cracks, &opts.curve) {
        Ok(a) => Some(a),
        Err(e) => {
            warnings.push(e.to_string());
            None
        }
    };
    let loading: Vec<CurveRow> = rows.iter().filter(|r| r.phase == 1).copied().collect();
    let sigma1_axis = loading
        .first()
        .or(rows.first())
        .map(|r| r.axes[0])
        .unwrap_or(1);
    let lateral3 = loading
        .first()
        .or(rows.first())
        .map(|r| r.axes[2])
        .unwrap_or(2);
    let lateral2 = loading
        .first()
        .or(rows.first())
        .map(|r| r.axes[1])
        .unwrap_or(0);

    // Localization over the snapshots.
    let frames = load_frames(run_dir, &mut warnings);
    let mut localization = None;
    // (figure name, title, positions, radii, values)
    let mut maps: Vec<MapJob> = Vec::new();
    if let (Some(ca), true) = (&curve, frames.len() >= 2) {
        let sign = if ca.loading == "tension" { -1.0 } else { 1.0 };
        let first_step = ca.stages[0].step;
        let start = frames
            .iter()
            .rposition(|f| f.step <= first_step)
            .unwrap_or(0);
        let fr = &frames[start..];
        let radii = &fr[0].radius;
        let radius = opts.strain_radius.unwrap_or_else(|| {
            if radii.is_empty() {
                // No radii: 1.5 × the mean nearest-neighbour spacing estimate from the box.
                let (lo, hi) = bbox(&fr[0].pos);
                let v = (hi - lo).iter().product::<f64>();
                1.5 * (v / fr[0].pos.len() as f64).cbrt()
            } else {
                StrainOptions::for_radii(radii).radius
            }
        });
        let sopts = StrainOptions::with_radius(radius);
        let a = axis_vec(sigma1_axis);
        let bopts = BandOptions {
            half_width: Some(opts.bands.half_width.unwrap_or(radius)),
            ..opts.bands
        };
        // Interior mask: particles whose reference position lies at least one strain radius
        // inside the specimen's reference bounding box. Surface particles have one-sided
        // neighbourhoods and spall off dynamically, which would dominate the top-10% share.
        let (blo, bhi) = bbox(&fr[0].pos);
        let interior: Vec<bool> = fr[0]
            .pos
            .iter()
            .map(|p| (0..3).all(|k| p[k] - blo[k] >= radius && bhi[k] - p[k] >= radius))
            .collect();
        let masked = |mut v: Vec<f64>| -> Vec<f64> {
            if interior.iter().filter(|&&b| b).count() >= 10 {
                for (x, &inside) in v.iter_mut().zip(&interior) {
                    if !inside {
                        *x = f64::NAN;
                    }
                }
            }
            v
        };
        let mut index_frames = Vec::new();
        let mut fields = Vec::new();
        for w in fr.windows(2) {
            let mut f = incremental_strain(&w[0].pos, &w[1].pos, &sopts);
            f.deviatoric = masked(std::mem::take(&mut f.deviatoric));
            let q = stress_at(&loading, sign, w[1].step);
            index_frames.push(IndexFrame {
                step: w[1].step,
                stress: q,
                frac_of_peak: q / ca.peak.stress,
                pre_peak: w[1].step <= ca.peak.step,
                index: concentration_index(&f.deviatoric, bopts.top_fraction),
            });
            fields.push(f.deviatoric);
        }
        let onset = localization_onset(&index_frames, &opts.onset);
        let last = fr.last().unwrap();
        let disp: Vec<Vec3> = fr[0]
            .pos
            .iter()
            .zip(&last.pos)
            .map(|(a, b)| b - a)
            .collect();
        let mut cum = displacement_gradient(&fr[0].pos, &disp, &sopts);
        cum.deviatoric = masked(std::mem::take(&mut cum.deviatoric));
        let final_bands = fit_bands(&fr[0].pos, &cum.deviatoric, a, &bopts);
        maps.push((
            "strain_final_midplane".into(),
            format!(
                "cumulative deviatoric strain, steps {}–{}",
                fr[0].step, last.step
            ),
            fr[0].pos.clone(),
            fr[0].radius.clone(),
            cum.deviatoric.clone(),
            None,
        ));
        let onset_bands = onset.onset.and_then(|o| {
            let k = index_frames.iter().position(|f| f.step == o.step)?;
            maps.push((
                "strain_onset_midplane".into(),
                format!("incremental deviatoric strain at onset (step {})", o.step),
                fr[k].pos.clone(),
                fr[k].radius.clone(),
                fields[k].clone(),
                None,
            ));
            Some(fit_bands(&fr[k].pos, &fields[k], a, &bopts))
        });
        let (damage_index, damage_bands) = match &last.damage {
            Some(d) if d.iter().any(|x| *x > 0.0) => {
                // Both mid-planes through σ1's axis: normal to σ3 (the σ1–σ2 plane) and
                // normal to σ2 (the σ1–σ3 plane, where bands striking along σ2 show).
                for (name, normal) in [
                    ("damage_midplane", None),
                    ("damage_midplane_s1s3", Some(lateral2)),
                ] {
                    maps.push((
                        name.into(),
                        format!("damage, step {}", last.step),
                        last.pos.clone(),
                        last.radius.clone(),
                        d.clone(),
                        normal,
                    ));
                }
                (
                    Some(concentration_index(d, bopts.top_fraction)),
                    Some(fit_bands(&last.pos, d, a, &bopts)),
                )
            }
            _ => (None, None),
        };
        localization = Some(LocalizationSummary {
            snapshots: fr.len(),
            strain_radius: radius,
            onset_percent_of_peak: onset.onset.map(|o| 100.0 * o.frac_of_peak),
            onset,
            final_bands,
            onset_bands,
            damage_index,
            damage_bands,
        });
    } else if frames.len() == 1 {
        warnings.push("only one snapshot: no incremental strain fields".into());
    }

    let field_maps: Vec<FieldMap> = maps
        .into_iter()
        .map(|(name, title, pos, radius, values, normal)| FieldMap {
            name,
            title,
            pos,
            radius,
            values,
            normal: normal.unwrap_or(lateral3),
            v_axis: sigma1_axis,
        })
        .collect();

    // Figures.
    let fig = run_dir.join("figures");
    let mut figures = Vec::new();
    if !opts.no_figures {
        let mut go = |r: Result<Vec<PathBuf>, AnalysisError>| match r {
            Ok(v) => figures.extend(v),
            Err(e) => warnings.push(e.to_string()),
        };
        go(plot::stress_strain_figure(
            &rows,
            curve.as_ref(),
            &title_of("stress–strain"),
            &fig.join("stress_strain"),
        ));
        go(plot::cracks_figure(
            &rows,
            &cracks,
            curve.as_ref(),
            &title_of("cracks"),
            &fig.join("cracks"),
        ));
        if let Some(l) = &localization {
            go(plot::localization_figure(
                &l.onset,
                &title_of("strain localization index"),
                &fig.join("localization_index"),
            ));
        }
        for f in &field_maps {
            let m = f.section();
            const AX: [&str; 3] = ["x", "y", "z"];
            let title = format!(
                "{}; mid-plane {} = {:.4} m",
                f.title,
                AX.get(f.normal).copied().unwrap_or("?"),
                f.plane()
            );
            let label = if f.name.starts_with("damage") {
                "damage D"
            } else {
                "ε_dev"
            };
            go(plot::midplane_figure(&m, &title, label, &fig.join(&f.name)));
        }
    }

    let report_md = run_dir.join("report.md");
    let analysis_json = run_dir.join("analysis.json");
    let summary_out = ReportSummary {
        run_dir: run_dir.to_path_buf(),
        curve,
        localization,
        figures,
        report_md: report_md.clone(),
        analysis_json: analysis_json.clone(),
        warnings,
        maps: field_maps,
    };
    let md = markdown(&summary_out, &run_name, method.as_deref());
    write_atomic(&report_md, md.as_bytes()).map_err(|e| AnalysisError::io(&report_md, e))?;
    let mut json: serde_json::Value = std::fs::read_to_string(&analysis_json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .filter(|v: &serde_json::Value| v.is_object())
        .unwrap_or_else(|| serde_json::json!({}));
    let obj = json.as_object_mut().unwrap();
    obj.insert(
        "curve".into(),
        serde_json::to_value(&summary_out.curve).unwrap_or_default(),
    );
    obj.insert(
        "localization".into(),
        serde_json::to_value(&summary_out.localization).unwrap_or_default(),
    );
    obj.insert(
        "report".into(),
        serde_json::json!({
            "figures": summary_out.figures.iter().map(|p| p.strip_prefix(run_dir).unwrap_or(p).to_string_lossy().into_owned()).collect::<Vec<_>>(),
            "report_md": "report.md",
            "warnings": summary_out.warnings,
        }),
    );
    let bytes = serde_json::to_vec_pretty(&json).unwrap_or_default();
    write_atomic(&analysis_json, &bytes).map_err(|e| AnalysisError::io(&analysis_json, e))?;
    Ok(summary_out)
}

fn bbox(pos: &[Vec3]) -> (Vec3, Vec3) {
    pos.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(l, h), p| (l.inf(p), h.sup(p)),
    )
}

fn bands_table(out: &mut String, b: &BandAnalysis) {
    let _ = writeln!(
        out,
        "Failure mode: **{}** ({} band(s); {} high-strain particles, end-zone share {:.0}%)\n",
        b.mode.label(),
        b.bands.len(),
        b.high_count,
        100.0 * b.end_share
    );
    if !b.bands.is_empty() {
        out.push_str("| band | angle to σ1 (°) | dip (°) | strike (°) | particles | share | contrast | thickness (m) |\n|---|---|---|---|---|---|---|---|\n");
        for (k, x) in b.bands.iter().enumerate() {
            let _ = writeln!(
                out,
                "| {} | {:.1} | {:.1} | {:.1} | {} | {:.0}% | {:.1} | {:.3} |",
                k + 1,
                x.angle_to_sigma1_deg,
                x.dip_deg,
                x.strike_deg,
                x.particles,
                100.0 * x.share,
                x.contrast,
                x.thickness
            );
        }
        out.push('\n');
    }
}

fn markdown(s: &ReportSummary, name: &str, method: Option<&str>) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Report: {name}{}\n",
        method.map(|m| format!(" ({m})")).unwrap_or_default()
    );
    o.push_str("Conventions: compression positive, shortening positive, SI units (stresses shown in MPa, moduli in GPa).\n\n");
    if let Some(c) = &s.curve {
        let mpa = |x: f64| format!("{:.2}", x / 1e6);
        let opt = |p: Option<crate::curve::CurvePoint>| match p {
            Some(p) => format!(
                "{} MPa ({:.1}% of peak, ε1 = {:.3}%)",
                mpa(p.stress),
                100.0 * p.frac_of_peak,
                100.0 * p.eps1
            ),
            None => "—".into(),
        };
        let peak_name = if c.loading == "tension" {
            "UTS"
        } else {
            "peak (σ1 − σ3)"
        };
        o.push_str("## Curve\n\n| quantity | value |\n|---|---|\n");
        let _ = writeln!(
            o,
            "| test | {} ({} loading rows), σ3 = {} MPa |",
            c.loading,
            c.loading_rows,
            mpa(c.confining)
        );
        let _ = writeln!(
            o,
            "| E | {:.2} GPa (R² = {:.4}, {} rows) |",
            c.young_modulus / 1e9,
            c.modulus_r2,
            c.modulus_rows
        );
        let _ = writeln!(o, "| ν | {:.3} |", c.poisson_ratio);
        let _ = writeln!(
            o,
            "| {peak_name} | {} MPa at ε1 = {:.3}% |",
            mpa(c.peak.stress),
            100.0 * c.peak.eps1
        );
        let _ = writeln!(
            o,
            "| residual | {} |",
            c.residual
                .map(|r| format!("{} MPa ({:.0}% of peak)", mpa(r), 100.0 * r / c.peak.stress))
                .unwrap_or("—".into())
        );
        let _ = writeln!(o, "| σci | {} |", opt(c.sigma_ci));
        let _ = writeln!(o, "| σcd | {} |", opt(c.sigma_cd));
        let _ = writeln!(o, "| first shear crack | {} |", opt(c.shear_onset));
        let _ = writeln!(
            o,
            "| cracks before the peak | {:.1}% of {} |",
            100.0 * c.share_before_peak,
            c.total_cracks.total
        );
        o.push_str("\nRules:\n");
        for r in [
            &c.modulus_rule,
            &c.residual_rule,
            &c.sigma_ci_rule,
            &c.sigma_cd_rule,
        ] {
            let _ = writeln!(o, "- {r}");
        }
        o.push_str("\n### Cracks per stage (0 start, 1 σci, 2 σcd, 3 peak, 4 end)\n\n| stage | tensile | shear | total | share of all | tensile share | shear share |\n|---|---|---|---|---|---|---|\n");
        for st in c
            .stage_cracks
            .iter()
            .chain(std::iter::once(&c.total_cracks))
        {
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {:.1}% | {:.1}% | {:.1}% |",
                st.stage,
                st.tensile,
                st.shear,
                st.total,
                100.0 * st.share_of_all,
                100.0 * st.tensile_share,
                100.0 * st.shear_share
            );
        }
        if c.cracks_before_loading > 0 {
            let _ = writeln!(
                o,
                "\nCracks before loading (consolidation): {}",
                c.cracks_before_loading
            );
        }
        o.push('\n');
    }
    if let Some(l) = &s.localization {
        o.push_str("## Localization\n\n");
        let _ = writeln!(
            o,
            "{} snapshots, strain neighbour radius {:.4} m.\n",
            l.snapshots, l.strain_radius
        );
        let _ = writeln!(
            o,
            "Onset: **{}** (baseline index {:.3}, threshold {:.3}).\n\nRule: {}\n",
            l.onset_percent_of_peak
                .map(|p| format!("{p:.1}% of peak"))
                .unwrap_or("not detected before the peak".into()),
            l.onset.baseline,
            l.onset.threshold,
            l.onset.rule
        );
        o.push_str("| step | stress (MPa) | % of peak | index |\n|---|---|---|---|\n");
        for f in &l.onset.frames {
            let _ = writeln!(
                o,
                "| {} | {:.2} | {:.1} | {:.3} |",
                f.step,
                f.stress / 1e6,
                100.0 * f.frac_of_peak,
                f.index
            );
        }
        o.push_str("\n### Final pattern (cumulative deviatoric strain)\n\n");
        bands_table(&mut o, &l.final_bands);
        if let Some(b) = &l.onset_bands {
            o.push_str("### At onset (incremental deviatoric strain)\n\n");
            bands_table(&mut o, b);
        }
        if let Some(b) = &l.damage_bands {
            let _ = writeln!(
                o,
                "### Damage field (last snapshot), index {:.3}\n",
                l.damage_index.unwrap_or(f64::NAN)
            );
            bands_table(&mut o, b);
        }
        let _ = writeln!(o, "Classifier rules: {}\n", l.final_bands.rules);
    }
    if !s.figures.is_empty() {
        o.push_str("## Figures\n\n");
        for f in s
            .figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            let rel = f.strip_prefix(&s.run_dir).unwrap_or(f);
            let _ = writeln!(o, "![{}]({})\n", rel.display(), rel.display());
        }
    }
    if !s.warnings.is_empty() {
        o.push_str("## Warnings\n\n");
        for w in &s.warnings {
            let _ = writeln!(o, "- {w}");
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strain::tests::{cloud, Lcg};
    use crate::vtu::{ParticleFrame, SnapshotWriter};
    use saxum_core::record::{cracks_csv, curve_csv};

    #[test]
    fn report_on_synthetic_run() {
        let dir = std::env::temp_dir().join(format!("saxum-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (rows, cracks) = crate::curve::tests::synthetic(12.5e9, 0.11, 86e6);
        write_atomic(&dir.join("curve.csv"), &curve_csv(&rows)).unwrap();
        write_atomic(&dir.join("cracks.csv"), &cracks_csv(&cracks)).unwrap();
        write_atomic(&dir.join("summary.json"), br#"{"method":"dem"}"#).unwrap();
        write_atomic(&dir.join("analysis.json"), br#"{"kept":1}"#).unwrap();
        // Snapshots every 400 steps from 60 to 4060; a 30° slip band grows from step 2460 on.
        let (base, radii) = cloud(5000, [1.0, 2.0, 1.0], 21);
        let th = 30f64.to_radians();
        let n = Vec3::new(th.cos(), -th.sin(), 0.0);
        let t = Vec3::new(th.sin(), th.cos(), 0.0);
        let c = Vec3::new(0.5, 1.0, 0.5);
        let mut g = Lcg(3);
        let mut pos = base.clone();
        let mut w = SnapshotWriter::new(&dir);
        for (k, step) in (60..=4060u64).step_by(400).enumerate() {
            if k > 0 {
                for (p, b) in pos.iter_mut().zip(&base) {
                    // Homogeneous shortening along y with noise.
                    *p += Vec3::new(
                        0.3e-4 * (b.x - 0.5),
                        -1e-4 * (b.y - 1.0),
                        0.3e-4 * (b.z - 0.5),
                    );
                    *p += 2e-6 * Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5);
                    if step >= 2460 && (b - c).dot(&n) > 0.0 {
                        *p += 2e-4 * t;
                    }
                }
            }
            let mut f = ParticleFrame {
                step,
                time: step as f64 * 1e-6,
                id: (0..pos.len() as u32).rev().collect(),
                pos: pos.iter().rev().copied().collect(),
                radius: radii.iter().rev().copied().collect(),
                ..Default::default()
            };
            f.damage = vec![0.0; pos.len()];
            w.write(&f, None).unwrap();
        }
        let s = report(&dir).unwrap();
        let l = s.localization.as_ref().unwrap();
        let onset = l.onset.onset.expect("onset");
        assert_eq!(onset.step, 2460, "{:?}", l.onset.frames);
        assert_eq!(
            l.final_bands.mode,
            crate::localization::FailureMode::SingleShear,
            "{:?}",
            l.final_bands.bands
        );
        assert!((l.final_bands.bands[0].angle_to_sigma1_deg - 30.0).abs() < 3.0);
        assert!(s.curve.as_ref().unwrap().sigma_cd.is_some());
        for f in &s.figures {
            assert!(
                std::fs::metadata(f).unwrap().len() > 1000,
                "{}",
                f.display()
            );
        }
        for name in [
            "stress_strain",
            "cracks",
            "localization_index",
            "strain_final_midplane",
            "strain_onset_midplane",
        ] {
            for ext in ["png", "svg"] {
                assert!(
                    dir.join("figures").join(format!("{name}.{ext}")).exists(),
                    "{name}.{ext}"
                );
            }
        }
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(md.contains("| E |") && md.contains("single shear"));
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("analysis.json")).unwrap())
                .unwrap();
        assert_eq!(j["kept"], 1);
        assert!(j["curve"]["young_modulus"].as_f64().unwrap() > 1e10);
        assert!(j["localization"]["onset_percent_of_peak"]
            .as_f64()
            .is_some());
        // Keep the figures for inspection when asked.
        if let Ok(keep) = std::env::var("SAXUM_KEEP_FIGURES") {
            let keep = PathBuf::from(keep);
            std::fs::create_dir_all(&keep).unwrap();
            for f in std::fs::read_dir(dir.join("figures")).unwrap() {
                let f = f.unwrap().path();
                std::fs::copy(&f, keep.join(f.file_name().unwrap())).unwrap();
            }
            std::fs::copy(dir.join("report.md"), keep.join("report.md")).unwrap();
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
