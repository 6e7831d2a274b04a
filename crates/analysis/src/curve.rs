//! Stress–strain curve analysis of one test (REFERENCE §2; seed 001, Fig. 5 and Fig. 6).
//!
//! Input: the rows of `curve.csv` ([`CurveRow`]) and the crack log. Only rows with
//! `phase == 1` (axial loading) are the loading part; consolidation rows are ignored, and
//! cracks formed before loading are counted apart (`cracks_before_loading`).
//!
//! ## Stress measure and sign
//! The loading stress is q = s·(σ1 − σ3) and the axial strain e = s·ε1, where s = +1 for a
//! compression test and s = −1 for a tension test (σ1 − σ3 most negative in absolute value, as
//! written by a direct tension test in compression-positive convention). So q and e are
//! positive in both cases and the peak is the UCS / triaxial strength, or the UTS.
//!
//! ## Rules (stated again in the output strings)
//! * **E** — tangent modulus: least-squares slope of q vs e over the pre-peak rows with
//!   q ∈ [10 %, 50 %] of the peak (REFERENCE §2); where the loading starts above 10 % of the
//!   peak (true triaxial: q starts at σ2 − σ3), of the rise from the first loading row's q0:
//!   q ∈ q0 + [10 %, 50 %]·(peak − q0).
//! * **ν** — −Δε_lat/Δε1, least-squares slope of ε_lat = (ε2 + ε3)/2 vs ε1 over the same rows.
//! * **Peak** — the maximum of q over the loading rows.
//! * **Residual** — the mean of q over the last 5 % (at least one row) of the post-peak rows;
//!   absent when the curve ends at the peak.
//! * **σci** (crack initiation) — with N_peak the cracks formed between the start of loading and
//!   the peak, the first pre-peak row whose crack count exceeds max(1 %·N_peak, 0) and that keeps
//!   growing: the count at the row a window w later (w = 2 % of the pre-peak rows, at least 1,
//!   capped at the peak) is larger still. Absent when no crack forms before the peak.
//! * **σcd** (crack damage) — the stress at the maximum of the volumetric strain εv
//!   (compaction positive) before the peak, i.e. the volumetric strain reversal. Absent when εv
//!   is still growing at the peak (no reversal) and for tension tests.
//! * **Stages** — boundaries 0 = start of loading, 1 = σci, 2 = σcd, 3 = peak, 4 = last row
//!   (seed 001 Fig. 5). A missing σci is placed at the start (stage 0–1 empty), a missing σcd at
//!   the peak (stage 2–3 empty); a boundary earlier than the one before it is moved up to it,
//!   so the stage intervals never overlap. Cracks of stage a–b are those formed after boundary a
//!   and up to boundary b (by step; the crack log if given, else the counters of `curve.csv`).

use saxum_core::crack::{CrackEvent, CrackMode};
use saxum_core::record::CurveRow;
use serde::{Deserialize, Serialize};

use crate::AnalysisError;

/// Options of [`analyze_curve`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveOptions {
    /// Lower bound of the modulus range as a fraction of the peak (0.1).
    pub modulus_lo: f64,
    /// Upper bound of the modulus range as a fraction of the peak (0.5).
    pub modulus_hi: f64,
    /// Fraction of the pre-peak crack count that marks crack initiation (0.01).
    pub ci_fraction: f64,
    /// Window of the "keeps growing" test, as a fraction of the pre-peak rows (0.02).
    pub ci_window: f64,
    /// Share of the post-peak rows averaged for the residual stress (0.05).
    pub residual_tail: f64,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions {
            modulus_lo: 0.1,
            modulus_hi: 0.5,
            ci_fraction: 0.01,
            ci_window: 0.02,
            residual_tail: 0.05,
        }
    }
}

/// A point of the curve: a stage boundary or a characteristic stress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Index into the loading rows (phase == 1 only).
    pub row: usize,
    /// Step of that row.
    pub step: u64,
    /// Axial strain ε1 at that row (shortening positive; negative in tension).
    pub eps1: f64,
    /// Loading stress q (Pa), positive: σ1 − σ3 in compression, −σ1 + σ3 in tension.
    pub stress: f64,
    /// q divided by the peak q.
    pub frac_of_peak: f64,
}

/// Crack counts of one stage (or of the whole test).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageCracks {
    /// Stage label, "0-1", "1-2", "2-3", "3-4".
    pub stage: String,
    /// Tensile (mode I) cracks formed in the stage.
    pub tensile: u64,
    /// Shear (mode II) cracks formed in the stage.
    pub shear: u64,
    /// tensile + shear.
    pub total: u64,
    /// Share of all cracks formed during loading (0..1; 0 when there are none).
    pub share_of_all: f64,
    /// Share of the stage's cracks that are tensile (0..1; 0 when the stage has none).
    pub tensile_share: f64,
    /// Share of the stage's cracks that are shear.
    pub shear_share: f64,
}

/// Result of [`analyze_curve`]. Stresses in Pa, strains dimensionless.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveAnalysis {
    /// "compression" or "tension".
    pub loading: String,
    /// Number of loading rows (phase == 1).
    pub loading_rows: usize,
    /// σ3 at the start of loading (Pa): the confining stress of a triaxial test.
    pub confining: f64,
    /// Young's modulus E (Pa); NaN when fewer than two rows fall in the range.
    pub young_modulus: f64,
    /// Poisson's ratio ν; NaN when undefined.
    pub poisson_ratio: f64,
    /// Coefficient of determination of the E fit.
    pub modulus_r2: f64,
    /// Rows used by the E and ν fits.
    pub modulus_rows: usize,
    /// The E/ν rule, in words.
    pub modulus_rule: String,
    /// Peak (UCS, triaxial strength or UTS).
    pub peak: CurvePoint,
    /// Residual stress (Pa), if the curve goes past the peak.
    pub residual: Option<f64>,
    /// Residual rule, in words.
    pub residual_rule: String,
    /// Crack initiation σci.
    pub sigma_ci: Option<CurvePoint>,
    /// σci rule, in words.
    pub sigma_ci_rule: String,
    /// Crack damage σcd.
    pub sigma_cd: Option<CurvePoint>,
    /// σcd rule, in words.
    pub sigma_cd_rule: String,
    /// Onset of shear cracking (first row with a shear crack), if any.
    pub shear_onset: Option<CurvePoint>,
    /// Stage boundaries 0, 1, 2, 3, 4 after the fallback rules of the module docs.
    pub stages: [CurvePoint; 5],
    /// Crack counts per stage, "0-1" … "3-4".
    pub stage_cracks: Vec<StageCracks>,
    /// All cracks formed during loading.
    pub total_cracks: StageCracks,
    /// Cracks formed before loading started (consolidation).
    pub cracks_before_loading: u64,
    /// Share of the loading cracks formed up to the peak.
    pub share_before_peak: f64,
}

fn slope(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxx += (a - mx) * (a - mx);
        sxy += (a - mx) * (b - my);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    let k = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    (k, r2)
}

/// Cumulative crack counts (tensile, shear) at each loading row.
fn crack_counts(rows: &[CurveRow], cracks: &[CrackEvent], first_step: u64) -> (Vec<[u64; 2]>, u64) {
    if cracks.is_empty() {
        let base = rows
            .first()
            .map(|r| [r.cracks_tensile, r.cracks_shear])
            .unwrap_or([0, 0]);
        let v = rows
            .iter()
            .map(|r| {
                [
                    r.cracks_tensile.saturating_sub(base[0]),
                    r.cracks_shear.saturating_sub(base[1]),
                ]
            })
            .collect();
        return (v, base[0] + base[1]);
    }
    let mut ev: Vec<(u64, CrackMode)> = cracks.iter().map(|e| (e.step, e.mode)).collect();
    ev.sort_by_key(|e| e.0);
    let before = ev.iter().filter(|e| e.0 <= first_step).count() as u64;
    let mut out = Vec::with_capacity(rows.len());
    let mut k = 0;
    let mut c = [0u64; 2];
    for r in rows {
        while k < ev.len() && ev[k].0 <= r.step {
            if ev[k].0 > first_step {
                match ev[k].1 {
                    CrackMode::Tensile => c[0] += 1,
                    CrackMode::Shear => c[1] += 1,
                }
            }
            k += 1;
        }
        out.push(c);
    }
    (out, before)
}

fn stage_cracks(label: &str, t: u64, s: u64, all: u64) -> StageCracks {
    let total = t + s;
    let f = |a: u64, b: u64| if b > 0 { a as f64 / b as f64 } else { 0.0 };
    StageCracks {
        stage: label.to_string(),
        tensile: t,
        shear: s,
        total,
        share_of_all: f(total, all),
        tensile_share: f(t, total),
        shear_share: f(s, total),
    }
}

/// Analyses a test curve: E, ν, peak, residual, σci, σcd, stages and crack shares (rules in
/// the module docs). `cracks` may be empty: the counters of `curve.csv` are used then.
pub fn analyze_curve(
    rows: &[CurveRow],
    cracks: &[CrackEvent],
    opts: &CurveOptions,
) -> Result<CurveAnalysis, AnalysisError> {
    let all_rows = rows;
    let rows: Vec<CurveRow> = all_rows.iter().filter(|r| r.phase == 1).copied().collect();
    if rows.len() < 2 {
        return Err(AnalysisError::Curve(format!(
            "{} loading rows (phase == 1); need at least 2",
            rows.len()
        )));
    }
    // Sign: compression when the largest |σ1 − σ3| is positive.
    let extreme = rows
        .iter()
        .map(|r| r.deviatoric())
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap_or(0.0);
    if extreme.abs().is_nan() || extreme == 0.0 {
        return Err(AnalysisError::Curve(
            "no deviatoric stress in the loading rows".into(),
        ));
    }
    let s = if extreme > 0.0 { 1.0 } else { -1.0 };
    let q: Vec<f64> = rows.iter().map(|r| s * r.deviatoric()).collect();
    let e1: Vec<f64> = rows.iter().map(|r| s * r.eps[0]).collect();
    let ip = (0..q.len())
        .max_by(|&a, &b| q[a].total_cmp(&q[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    let peak_q = q[ip];
    let point = |i: usize| CurvePoint {
        row: i,
        step: rows[i].step,
        eps1: rows[i].eps[0],
        stress: q[i],
        frac_of_peak: q[i] / peak_q,
    };

    // E and ν, over the window of the stress rise of the loading: from 0 in a uniaxial or
    // conventional triaxial test; from the stress at the start of loading where that is
    // already above the window's lower bound (true triaxial: σ1 − σ3 starts at σ2 − σ3).
    let q0 = if q[0] > opts.modulus_lo * peak_q {
        q[0]
    } else {
        0.0
    };
    let (lo, hi) = (
        q0 + opts.modulus_lo * (peak_q - q0),
        q0 + opts.modulus_hi * (peak_q - q0),
    );
    let sel: Vec<usize> = (0..=ip).filter(|&i| q[i] >= lo && q[i] <= hi).collect();
    let xs: Vec<f64> = sel.iter().map(|&i| e1[i]).collect();
    let ys: Vec<f64> = sel.iter().map(|&i| q[i]).collect();
    let (young, r2) = slope(&xs, &ys);
    let eps1_raw: Vec<f64> = sel.iter().map(|&i| rows[i].eps[0]).collect();
    let lat: Vec<f64> = sel
        .iter()
        .map(|&i| 0.5 * (rows[i].eps[1] + rows[i].eps[2]))
        .collect();
    let (k_lat, _) = slope(&eps1_raw, &lat);
    let poisson = -k_lat;

    // Residual.
    let post = q.len() - 1 - ip;
    let residual = if post > 0 {
        let n = ((post as f64 * opts.residual_tail).ceil() as usize).clamp(1, post);
        Some(q[q.len() - n..].iter().sum::<f64>() / n as f64)
    } else {
        None
    };

    // Cracks.
    let first_step = rows[0].step;
    let (counts, before) = crack_counts(&rows, cracks, first_step);
    let tot = |i: usize| counts[i][0] + counts[i][1];
    let n_peak = tot(ip);
    let sigma_ci = if n_peak > 0 {
        let thr = opts.ci_fraction * n_peak as f64;
        let w = ((ip as f64 * opts.ci_window).ceil() as usize).max(1);
        (0..=ip)
            .find(|&i| {
                let j = (i + w).min(ip);
                tot(i) as f64 > thr && (j == i && i == ip || tot(j) > tot(i))
            })
            .map(point)
    } else {
        None
    };
    // σcd: maximum of εv before the peak (compression only).
    let sigma_cd = if s > 0.0 {
        let icd = (0..=ip)
            .max_by(|&a, &b| rows[a].eps_v.total_cmp(&rows[b].eps_v).then(b.cmp(&a)))
            .unwrap_or(ip);
        if icd < ip {
            Some(point(icd))
        } else {
            None
        }
    } else {
        None
    };
    let shear_onset = (0..rows.len()).find(|&i| counts[i][1] > 0).map(point);

    // Stages.
    let b1 = sigma_ci.map(|p| p.row).unwrap_or(0).min(ip);
    let b2 = sigma_cd.map(|p| p.row).unwrap_or(ip).max(b1).min(ip);
    let last = rows.len() - 1;
    let bounds = [0, b1, b2, ip, last];
    let all = tot(last);
    let labels = ["0-1", "1-2", "2-3", "3-4"];
    let stage_list: Vec<StageCracks> = (0..4)
        .map(|k| {
            let (a, b) = (bounds[k], bounds[k + 1]);
            let t = counts[b][0] - counts[a][0];
            let sh = counts[b][1] - counts[a][1];
            // Stage 0-1 includes the cracks of the first row itself.
            let (t, sh) = if k == 0 {
                (t + counts[0][0], sh + counts[0][1])
            } else {
                (t, sh)
            };
            stage_cracks(labels[k], t, sh, all)
        })
        .collect();
    let total_cracks = stage_cracks("0-4", counts[last][0], counts[last][1], all);

    let pct = |f: f64| f * 100.0;
    Ok(CurveAnalysis {
        loading: if s > 0.0 { "compression" } else { "tension" }.into(),
        loading_rows: rows.len(),
        confining: rows[0].sig[2],
        young_modulus: young,
        poisson_ratio: poisson,
        modulus_r2: r2,
        modulus_rows: sel.len(),
        modulus_rule: format!(
            "tangent E: least-squares slope of (sigma1 - sigma3) vs eps1 over pre-peak rows with \
             stress in [{:.0}%, {:.0}%] of peak (of the rise from the stress at the start of \
             loading when that is above the lower bound, as in a true-triaxial test); nu = \
             -slope of eps_lat = (eps2 + eps3)/2 vs eps1 over the same rows",
            pct(opts.modulus_lo),
            pct(opts.modulus_hi)
        ),
        peak: point(ip),
        residual,
        residual_rule: format!(
            "mean stress over the last {:.0}% of the post-peak rows (at least one row)",
            pct(opts.residual_tail)
        ),
        sigma_ci,
        sigma_ci_rule: format!(
            "first pre-peak row whose crack count (since loading start) exceeds {:.1}% of the \
             count at peak and is exceeded again {:.0}% of the pre-peak rows later",
            pct(opts.ci_fraction),
            pct(opts.ci_window)
        ),
        sigma_cd,
        sigma_cd_rule: "stress at the maximum of the volumetric strain eps_v (compaction \
                        positive) before the peak (volumetric strain reversal); none if eps_v \
                        still grows at the peak or in tension"
            .into(),
        shear_onset,
        stages: bounds.map(point),
        stage_cracks: stage_list,
        total_cracks,
        cracks_before_loading: before,
        share_before_peak: if all > 0 {
            tot(ip) as f64 / all as f64
        } else {
            0.0
        },
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Synthetic compression curve: linear with E and ν up to 40 % of peak, then softening
    /// towards a peak at ε1 = 1 %, then a drop to a residual plateau. εv peaks at row `icd`.
    pub(crate) fn synthetic(e: f64, nu: f64, peak: f64) -> (Vec<CurveRow>, Vec<CrackEvent>) {
        let mut rows = Vec::new();
        let mut cracks = Vec::new();
        let eps_peak = 1.5 * peak / e; // nonlinear hardening to the peak
        let n = 400;
        let mut step = 0u64;
        // consolidation rows (phase 0), ignored
        for k in 0..5 {
            rows.push(CurveRow {
                step,
                sig: [1e5 * k as f64, 1e5 * k as f64, 1e5 * k as f64],
                phase: 0,
                ..Default::default()
            });
            step += 10;
        }
        let mut n_cracks = 0u64;
        for i in 0..=n {
            let t = i as f64 / n as f64; // 0..1 over the whole test; peak at t = 0.7
            let (e1, q);
            if t <= 0.7 {
                e1 = eps_peak * t / 0.7;
                // linear up to 0.5·peak (e1 = 0.5 peak / E), then a smooth cap to the peak
                let el = peak * 0.5 / e;
                q = if e1 <= el {
                    e * e1
                } else {
                    let x = (e1 - el) / (eps_peak - el); // 0..1
                    0.5 * peak + 0.5 * peak * (2.0 * x - x * x)
                };
            } else {
                let x = (t - 0.7) / 0.3;
                e1 = eps_peak * (1.0 + 0.3 * x);
                q = peak * (1.0 - 0.6 * (x * 4.0).min(1.0));
            }
            // lateral: elastic Poisson + dilatancy after 0.5·peak strain
            let el = peak * 0.5 / e;
            let dil = if e1 > el {
                3.0 * (e1 - el).powi(2) / el
            } else {
                0.0
            };
            let lat = -nu * e1 - dil;
            let sig3 = 1e5;
            step += 10;
            // cracks: start at t = 0.3, grow quadratically
            let want = if t > 0.3 {
                ((t - 0.3) * 100.0).powi(2) as u64
            } else {
                0
            };
            while n_cracks < want {
                n_cracks += 1;
                cracks.push(CrackEvent {
                    step,
                    time: 0.0,
                    pos: [0.0; 3],
                    mode: if n_cracks.is_multiple_of(50) {
                        CrackMode::Shear
                    } else {
                        CrackMode::Tensile
                    },
                    normal: [1.0, 0.0, 0.0],
                    area: 1.0,
                    ids: [0, 1],
                });
            }
            rows.push(CurveRow {
                step,
                time: step as f64,
                eps: [e1, lat, lat],
                eps_v: e1 + 2.0 * lat,
                sig: [q + sig3, sig3, sig3],
                phase: 1,
                axes: [1, 0, 2],
                ..Default::default()
            });
        }
        (rows, cracks)
    }

    #[test]
    fn synthetic_curve_known_values() {
        let (e, nu, peak) = (12.5e9, 0.11, 86e6);
        let (rows, cracks) = synthetic(e, nu, peak);
        let a = analyze_curve(&rows, &cracks, &CurveOptions::default()).unwrap();
        assert_eq!(a.loading, "compression");
        assert!(
            (a.young_modulus - e).abs() / e < 1e-9,
            "E {}",
            a.young_modulus
        );
        assert!(
            (a.poisson_ratio - nu).abs() < 1e-9,
            "nu {}",
            a.poisson_ratio
        );
        assert!((a.peak.stress - peak).abs() / peak < 1e-9);
        // εv = e1(1 − 2ν) − 2·3(e1 − el)²/el: maximum at e1 − el = (1 − 2ν)·el/12.
        let el = 0.5 * peak / e;
        let e_cd = el + (1.0 - 2.0 * nu) * el / 12.0;
        let x = (e_cd - el) / (1.5 * peak / e - el);
        let q_cd = 0.5 * peak + 0.5 * peak * (2.0 * x - x * x);
        let cd = a.sigma_cd.unwrap();
        assert!(
            (cd.stress - q_cd).abs() / peak < 0.01,
            "cd {} vs {}",
            cd.stress,
            q_cd
        );
        // residual: plateau at 0.4·peak
        assert!((a.residual.unwrap() - 0.4 * peak).abs() / peak < 1e-9);
        // σci: cracks n = ((t − 0.3)·100)², 1600 at the peak (t = 0.7): 1% = 16 cracks is
        // exceeded at t > 0.34, i.e. loading row 137 (t = row/400).
        let ci = a.sigma_ci.unwrap();
        assert!((136..=138).contains(&ci.row), "ci row {}", ci.row);
        let shares: f64 = a.stage_cracks.iter().map(|s| s.share_of_all).sum();
        assert!((shares - 1.0).abs() < 1e-12);
        assert_eq!(a.total_cracks.total as usize, cracks.len());
        assert!(a.total_cracks.shear > 0);
        assert!(a.stages[1].row <= a.stages[2].row && a.stages[2].row <= a.stages[3].row);
        // Row counters give the same stage counts as the crack log.
        let mut rows2 = rows.clone();
        for r in rows2.iter_mut() {
            r.cracks_tensile = cracks
                .iter()
                .filter(|c| c.step <= r.step && c.mode == CrackMode::Tensile)
                .count() as u64;
            r.cracks_shear = cracks
                .iter()
                .filter(|c| c.step <= r.step && c.mode == CrackMode::Shear)
                .count() as u64;
        }
        let b = analyze_curve(&rows2, &[], &CurveOptions::default()).unwrap();
        assert_eq!(a.stage_cracks, b.stage_cracks);
    }

    #[test]
    fn tension_curve_gives_uts() {
        let mut rows = Vec::new();
        for i in 0..100 {
            let e1 = -1e-5 * i as f64;
            let s1 = if i < 80 {
                1e10 * e1
            } else {
                1e10 * -79e-5 * (1.0 - (i - 79) as f64 / 20.0)
            };
            rows.push(CurveRow {
                step: i,
                eps: [e1, 0.2 * -e1, 0.2 * -e1],
                sig: [s1, 0.0, 0.0],
                phase: 1,
                ..Default::default()
            });
        }
        let a = analyze_curve(&rows, &[], &CurveOptions::default()).unwrap();
        assert_eq!(a.loading, "tension");
        assert!((a.peak.stress - 7.9e6).abs() < 1.0);
        assert!((a.young_modulus - 1e10).abs() / 1e10 < 1e-9);
        assert!((a.poisson_ratio - 0.2).abs() < 1e-9);
        assert!(a.sigma_cd.is_none());
        assert!(analyze_curve(&rows[..1], &[], &CurveOptions::default()).is_err());
    }

    #[test]
    fn true_triaxial_modulus_is_fitted_over_the_rise_from_the_start_of_loading() {
        // σ1 − σ3 starts at σ2 − σ3 = 15 MPa and rises linearly (E = 10 GPa, ν = 0.2) to a
        // peak of 25 MPa: no row lies in [10%, 50%] of the peak (2.5–12.5 MPa).
        let mut rows = Vec::new();
        for i in 0..120u64 {
            let e1 = 1e-5 * i as f64;
            let q = if i <= 100 {
                15e6 + 1e10 * e1
            } else {
                25e6 - 1e6 * (i - 100) as f64
            };
            rows.push(CurveRow {
                step: i,
                eps: [e1, -0.2 * e1, -0.2 * e1],
                sig: [q + 5e6, 20e6, 5e6],
                phase: 1,
                ..Default::default()
            });
        }
        let a = analyze_curve(&rows, &[], &CurveOptions::default()).unwrap();
        assert!((a.peak.stress - 25e6).abs() < 1.0);
        assert!(a.modulus_rows > 10, "{} rows", a.modulus_rows);
        assert!(
            (a.young_modulus - 1e10).abs() / 1e10 < 1e-9,
            "{}",
            a.young_modulus
        );
        assert!((a.poisson_ratio - 0.2).abs() < 1e-9);
    }
}
