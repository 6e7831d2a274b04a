//! Rock strength criteria as pure formulas of the principal stresses and the criterion
//! parameters, independent of the particle method: a continuum method evaluates them per
//! particle, the analysis crate fits them to failure data (`saxum_analysis::fit`).
//!
//! Rock-mechanics convention: compression positive, σ1 ≥ σ2 ≥ σ3; any consistent stress unit
//! (Pa in the solver, MPa for fitted laboratory data).
//!
//! * **Mohr–Coulomb**: σ1 = σc + kσ3, k = (1 + sin φ)/(1 − sin φ) ([`k_of_friction`]).
//! * **Linear unified strength theory** (Yu 1991; REFERENCE §4):
//!   F1 = σ1 − k(bσ2 + σ3)/(1 + b), F2 = (σ1 + bσ2)/(1 + b) − kσ3, failure when
//!   max(F1, F2) = σc ([`unified_f`]). max(F1, F2) equals Yu's piecewise rule (F1 when
//!   σ2 ≤ (σ1 + kσ3)/(1 + k), else F2): see [`yu_piecewise`]. Solved for σ1, the strength is
//!   the smaller of σc + k(bσ2 + σ3)/(1 + b) and (1 + b)(σc + kσ3) − bσ2
//!   ([`linear_unified_strength`]). b = 0 is Mohr–Coulomb, b = 1 the twin-shear criterion.
//! * **Nonlinear unified (Hoek–Brown type)** (Yu, Zan, Zhao & Yoshimine 2002)
//!   **[reconstructed form]**: with X = (bσ2 + σ3)/(1 + b),
//!   branch 1: σ1 = X + sqrt(mσcX + sσc²); branch 2:
//!   σ1 = (1 + b)(σ3 + sqrt(mσcσ3 + sσc²)) − bσ2; the strength is the smaller σ1
//!   ([`nonlinear_unified_strength`]). b = 0 is Hoek–Brown, b = 1 the nonlinear twin-shear
//!   criterion. Negative arguments of the square roots (deep tension) are clamped at 0; a
//!   tension cut-off, where a model has one, governs tension.

/// k = (1 + sin φ)/(1 − sin φ) for φ in degrees.
pub fn k_of_friction(friction_deg: f64) -> f64 {
    let s = friction_deg.to_radians().sin();
    (1.0 + s) / (1.0 - s)
}

/// (F1, F2) of the linear unified criterion for sorted principal stresses `s` = [σ1, σ2, σ3].
#[inline]
pub fn unified_f(s: [f64; 3], k: f64, b: f64) -> (f64, f64) {
    let f1 = s[0] - k * (b * s[1] + s[2]) / (1.0 + b);
    let f2 = (s[0] + b * s[1]) / (1.0 + b) - k * s[2];
    (f1, f2)
}

/// Yu's piecewise form of the linear unified criterion: F1 when σ2 ≤ (σ1 + kσ3)/(1 + k),
/// else F2.
pub fn yu_piecewise(s: [f64; 3], k: f64, b: f64) -> f64 {
    let (f1, f2) = unified_f(s, k, b);
    if s[1] <= (s[0] + k * s[2]) / (1.0 + k) {
        f1
    } else {
        f2
    }
}

/// σ1 at failure of the linear unified criterion for σ2, σ3 (any consistent unit): F1 = σc
/// and F2 = σc solved for σ1; max(F1, F2) reaches σc at the smaller σ1.
#[inline]
pub fn linear_unified_strength(s2: f64, s3: f64, sigma_c: f64, k: f64, b: f64) -> f64 {
    let a = sigma_c + k * (b * s2 + s3) / (1.0 + b);
    let c = (1.0 + b) * (sigma_c + k * s3) - b * s2;
    a.min(c)
}

/// σ1 at failure of the nonlinear unified criterion (any consistent unit).
#[inline]
pub fn nonlinear_unified_strength(s2: f64, s3: f64, sigma_c: f64, m: f64, s: f64, b: f64) -> f64 {
    let x = (b * s2 + s3) / (1.0 + b);
    let sc2 = s * sigma_c * sigma_c;
    let a = x + (m * sigma_c * x + sc2).max(0.0).sqrt();
    let c = (1.0 + b) * (s3 + (m * sigma_c * s3 + sc2).max(0.0).sqrt()) - b * s2;
    a.min(c)
}

/// One test at failure: σ3, σ2, σ1 (compression positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueTriaxialPoint {
    /// Minor principal stress.
    pub s3: f64,
    /// Intermediate principal stress.
    pub s2: f64,
    /// Major principal stress at failure.
    pub s1: f64,
}

/// Reads a `sigma3,sigma2,sigma1` CSV; lines starting with `#` and the header are skipped.
pub fn read_csv(path: &std::path::Path) -> Result<Vec<TrueTriaxialPoint>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_csv(&text)
}

/// Parses the text of a `sigma3,sigma2,sigma1` CSV.
pub fn parse_csv(text: &str) -> Result<Vec<TrueTriaxialPoint>, String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with("sigma") {
            continue;
        }
        let v: Result<Vec<f64>, _> = l.split(',').map(|x| x.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() == 3 => {
                let p = TrueTriaxialPoint {
                    s3: v[0],
                    s2: v[1],
                    s1: v[2],
                };
                check_point(&p).map_err(|e| format!("line {}: {e}", n + 1))?;
                out.push(p)
            }
            _ => return Err(format!("line {}: expected three numbers, got `{l}`", n + 1)),
        }
    }
    check_points(&out)?;
    Ok(out)
}

/// A failure point must be finite, σ1 the major stress (σ1 ≥ σ2 and σ1 ≥ σ3, compression
/// positive) and σ1 > 0. σ2 slightly below σ3 is accepted: lab series at σ2 ≈ σ3 report it.
pub fn check_point(p: &TrueTriaxialPoint) -> Result<(), String> {
    let (s1, s2, s3) = (p.s1, p.s2, p.s3);
    if !(s1.is_finite() && s2.is_finite() && s3.is_finite()) {
        return Err(format!(
            "non-finite stress (σ3, σ2, σ1) = ({s3}, {s2}, {s1})"
        ));
    }
    if !(s1 >= s2 && s1 >= s3) {
        return Err(format!(
            "σ1 must be the major stress (σ1 ≥ σ2, σ1 ≥ σ3, compression positive), got \
             (σ3, σ2, σ1) = ({s3}, {s2}, {s1})"
        ));
    }
    if s1 <= 0.0 {
        return Err(format!(
            "σ1 at failure must be > 0 (compression positive), got {s1}"
        ));
    }
    Ok(())
}

/// The envelope has three parameters: the data must hold at least three distinct confinements
/// (σ3, σ2), or every fit is degenerate.
pub fn check_points(data: &[TrueTriaxialPoint]) -> Result<(), String> {
    let mut states: Vec<(f64, f64)> = data.iter().map(|p| (p.s3, p.s2)).collect();
    states.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    states.dedup();
    if states.len() < 3 {
        return Err(format!(
            "need failure points at 3 or more distinct confinements (σ3, σ2) to fit a \
             three-parameter envelope, got {} point(s) at {} confinement(s)",
            data.len(),
            states.len()
        ));
    }
    Ok(())
}
