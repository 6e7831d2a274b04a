//! Strength envelopes as calibration targets ([`saxum_core::scene::calibration::Envelope`]): the expansion of an envelope's
//! failure points into tests and σ1 targets, the criterion slopes of the physics-based first
//! step, and the envelope report (`envelope.md`, `envelope.csv`, `figures/envelope.png`).

use crate::scene::{self, LoadingConfig, Scene};
use saxum_core::io::write_atomic;
use saxum_core::scene::calibration::{
    CalibrationTest, EnvelopePoint, LoadedCalibration, Quantity, Target, Tolerance,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The `--set` overrides that put failure point `p` into the envelope scene `s`: σ3 and σ2 of
/// a true-triaxial loading (σ2 below σ3 simulated at σ3), or the confinement of a triaxial one.
fn point_sets(s: &Scene, p: &EnvelopePoint, k: usize) -> Result<Vec<String>, String> {
    match s.loading {
        LoadingConfig::TrueTriaxial { .. } => Ok(vec![
            format!("loading.sigma3={:e}", p.s3),
            format!("loading.sigma2={:e}", p.s2.max(p.s3)),
        ]),
        LoadingConfig::Triaxial { .. } => {
            if p.s2 > p.s3 * 1.01 + 1e3 {
                return Err(format!(
                    "point {k} has σ2 = {:e} Pa above σ3 = {:e} Pa: a conventional triaxial \
                     scene holds σ2 = σ3; use a TrueTriaxial scene",
                    p.s2, p.s3
                ));
            }
            Ok(vec![format!("loading.confining={:e}", p.s3)])
        }
        _ => Err(
            "the envelope's scene needs Triaxial or TrueTriaxial loading (its points set σ3 and \
             σ2)"
            .into(),
        ),
    }
}

/// The name of point k's test.
pub fn point_test(k: usize) -> String {
    format!("p{k}")
}

/// An envelope's expansion.
pub struct Expanded {
    /// The calibration the iterations run: the file's tests and targets, then one test and
    /// σ1 target per fitted point.
    pub fit: LoadedCalibration,
    /// Every point as a test with its σ1 target (the confirmation at the best parameters).
    pub all: LoadedCalibration,
    /// Indices of the fitted points' targets in `fit.calibration.targets`.
    pub group: Vec<usize>,
    /// The fitted points (indices into the envelope's points).
    pub fitted: Vec<usize>,
    /// The envelope's scene as one test `envelope` without a point's stresses (the
    /// calibrated `envelope.ron`).
    pub scene: LoadedCalibration,
}

/// Expands the envelope of `lc` (None without one). Errors name the calibration file's
/// envelope fields.
pub fn expand(lc: &LoadedCalibration) -> Result<Option<Expanded>, String> {
    let Some(e) = &lc.calibration.envelope else {
        return Ok(None);
    };
    let path = lc.envelope_scene.clone().unwrap_or_default();
    let base = scene::load_with(&path, &e.sets)
        .map_err(|m| lc.error("envelope.scene", m.to_string()).to_string())?;
    let mut tests = Vec::new();
    let mut targets = Vec::new();
    for (k, p) in lc.envelope_points.iter().enumerate() {
        let name = point_test(k);
        if lc.calibration.tests.iter().any(|t| t.name == name) {
            return Err(lc
                .error(
                    "tests",
                    format!("test name {name:?} is taken by the envelope's point {k}"),
                )
                .to_string());
        }
        let mut sets = e.sets.clone();
        sets.extend(
            point_sets(&base.scene, p, k)
                .map_err(|m| lc.error("envelope.points", m).to_string())?,
        );
        tests.push(CalibrationTest {
            name: name.clone(),
            scene: e.scene.clone(),
            sets,
        });
        targets.push(Target {
            test: name,
            quantity: Quantity::Sigma1,
            value: p.s1,
            tolerance: Tolerance::Relative(e.rms),
            weight: e.weight,
        });
    }
    let fitted: Vec<usize> = if e.fit.is_empty() {
        (0..tests.len()).collect()
    } else {
        e.fit.clone()
    };
    let mut fit = lc.clone();
    let n0 = fit.calibration.targets.len();
    for &k in &fitted {
        fit.calibration.tests.push(tests[k].clone());
        fit.calibration.targets.push(targets[k].clone());
        fit.scenes.push(path.clone());
    }
    let mut scene = lc.clone();
    scene.scenes = vec![path.clone()];
    scene.calibration.tests = vec![CalibrationTest {
        name: "envelope".into(),
        scene: e.scene.clone(),
        sets: e.sets.clone(),
    }];
    scene.calibration.targets = Vec::new();
    let mut all = lc.clone();
    all.scenes = vec![path; tests.len()];
    all.calibration.tests = tests;
    all.calibration.targets = targets;
    Ok(Some(Expanded {
        fit,
        all,
        group: (n0..n0 + fitted.len()).collect(),
        fitted,
        scene,
    }))
}

/// The σ2 and σ3 a scene's loading holds (Pa): (σ3, σ3) for triaxial, (0, 0) otherwise.
fn confinement(s: &Scene) -> (f64, f64) {
    match s.loading {
        LoadingConfig::TrueTriaxial { sigma2, sigma3, .. } => (sigma2, sigma3),
        LoadingConfig::Triaxial { confining, .. } => (confining, confining),
        _ => (0.0, 0.0),
    }
}

/// σ1 at failure of a GPD scene's own strength criterion at its loading's σ2, σ3 (None for a
/// scene of another method).
fn criterion_sigma1(s: &Scene) -> Option<f64> {
    let g = s.method.gpd()?;
    let (s2, s3) = confinement(s);
    let c = saxum_gpd::criterion::from_config(g.criterion.as_ref()?);
    Some(c.strength(s2, s3, 1.0))
}

/// Per test and parameter, the slopes d ln σ1 / d ln p and d ln(σ1 − σ3) / d ln p of the
/// test scene's own strength criterion at `values` (central differences of ±1% in p); 0
/// where the scene has no criterion. `scene_at(k, values)` builds test k's scene.
pub fn criterion_slopes(
    tests: usize,
    values: &[f64],
    scene_at: impl Fn(usize, &[f64]) -> Result<Scene, String>,
) -> Vec<Vec<(f64, f64)>> {
    let h = 0.01f64;
    (0..tests)
        .map(|k| {
            (0..values.len())
                .map(|j| {
                    let at = |f: f64| {
                        let mut v = values.to_vec();
                        v[j] *= f;
                        let s = scene_at(k, &v).ok()?;
                        let s1 = criterion_sigma1(&s)?;
                        Some((s1, s1 - confinement(&s).1))
                    };
                    match (at(1.0 + h), at(1.0 - h)) {
                        (Some(a), Some(b)) if a.0 > 0.0 && b.0 > 0.0 && a.1 > 0.0 && b.1 > 0.0 => {
                            let d = (1.0 + h).ln() - (1.0 - h).ln();
                            ((a.0 / b.0).ln() / d, (a.1 / b.1).ln() / d)
                        }
                        _ => (0.0, 0.0),
                    }
                })
                .collect()
        })
        .collect()
}

/// The envelope's agreement at the best parameters: per point lab and simulated σ1.
pub struct Report {
    /// (point, simulated σ1 (Pa; NaN without a peak)).
    pub points: Vec<(EnvelopePoint, f64)>,
    /// RMS relative error of σ1 over the points with a value.
    pub rms_relative: f64,
    /// RMS of ln(σ1_sim/σ1_lab), the quantity of the met rule.
    pub rms_log: f64,
    /// RMS error of σ1 (Pa).
    pub rms_abs: f64,
    /// Points without a value.
    pub missing: usize,
}

impl Report {
    /// The report of lab points `pts` and simulated σ1 `sim`.
    pub fn new(pts: &[EnvelopePoint], sim: &[f64]) -> Report {
        let ok: Vec<(f64, f64)> = pts
            .iter()
            .zip(sim)
            .filter(|(_, s)| s.is_finite() && **s > 0.0)
            .map(|(p, s)| (p.s1, *s))
            .collect();
        let n = ok.len().max(1) as f64;
        let ms = |f: &dyn Fn(f64, f64) -> f64| {
            (ok.iter().map(|&(l, s)| f(l, s).powi(2)).sum::<f64>() / n).sqrt()
        };
        Report {
            points: pts.iter().copied().zip(sim.iter().copied()).collect(),
            rms_relative: ms(&|l, s| s / l - 1.0),
            rms_log: ms(&|l, s| (s / l).ln()),
            rms_abs: ms(&|l, s| s - l),
            missing: pts.len() - ok.len(),
        }
    }

    /// Whether it meets an RMS tolerance (the met rule: RMS of ln ratios ≤ ln(1 + tol), and
    /// every point has a value).
    pub fn met(&self, tol: f64) -> bool {
        self.missing == 0 && self.rms_log <= tol.ln_1p()
    }
}

/// Writes `envelope.csv`, `envelope.md` and `figures/envelope.png|svg`; returns the files.
pub fn write(
    dir: &Path,
    name: &str,
    fitted: &[usize],
    tol: f64,
    r: &Report,
) -> Result<Vec<PathBuf>, String> {
    let mut csv =
        String::from("point,fitted,sigma3_pa,sigma2_pa,sigma1_lab_pa,sigma1_sim_pa,error\n");
    let mut md = format!(
        "# Envelope of calibration `{name}` at the best parameters\n\n\
         σ1 at failure, simulated against the lab, MPa (compression positive); `fit`: the \
         point was simulated by the iterations.\n\n\
         | point | fit | σ3 | σ2 | σ1 lab | σ1 simulated | error |\n|---|---|---|---|---|---|---|\n"
    );
    for (k, (p, s)) in r.points.iter().enumerate() {
        let f = fitted.contains(&k);
        let e = s / p.s1 - 1.0;
        let _ = writeln!(
            csv,
            "{k},{},{:e},{:e},{:e},{:e},{:e}",
            f as u8, p.s3, p.s2, p.s1, s, e
        );
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:+.1}% |",
            point_test(k),
            if f { "✓" } else { "" },
            p.s3 / 1e6,
            p.s2 / 1e6,
            p.s1 / 1e6,
            s / 1e6,
            100.0 * e
        );
    }
    let _ = writeln!(
        md,
        "\nOver {} points: RMS error {:.1}% of σ1 ({:.1} MPa; RMS of ln(σ1_sim/σ1_lab) {:.4}); \
         tolerance {:.1}%: **{}**.",
        r.points.len() - r.missing,
        100.0 * r.rms_relative,
        r.rms_abs / 1e6,
        r.rms_log,
        100.0 * tol,
        if r.met(tol) { "met" } else { "not met" }
    );
    if r.missing > 0 {
        let _ = writeln!(md, "\n{} point(s) gave no peak.", r.missing);
    }
    let files = vec![dir.join("envelope.csv"), dir.join("envelope.md")];
    write_atomic(&files[0], csv.as_bytes()).map_err(|e| format!("{}: {e}", files[0].display()))?;
    write_atomic(&files[1], md.as_bytes()).map_err(|e| format!("{}: {e}", files[1].display()))?;
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| format!("{}: {e}", figs.display()))?;
    let pts: Vec<(f64, f64, f64, f64)> = r
        .points
        .iter()
        .map(|(p, s)| (p.s3 / 1e6, p.s2 / 1e6, p.s1 / 1e6, s / 1e6))
        .collect();
    let mut out = files;
    match saxum_analysis::plot::envelope_figure(
        &figs.join("envelope"),
        &format!("{name}: σ1 at failure against σ2, per σ3 (MPa)"),
        &pts,
    ) {
        Ok(f) => out.extend(f),
        Err(e) => eprintln!("warning: no envelope figure: {e}"),
    }
    Ok(out)
}
