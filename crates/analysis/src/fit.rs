//! Least-squares fits of strength criteria to true-triaxial data (REFERENCE §4; Dunham
//! dolomite, Mogi 1971).
//!
//! The misfit is on σ1: RMS = sqrt(mean (σ1_pred(σ2, σ3) − σ1_obs)²), σ1_pred from the
//! criteria of [`saxum_core::strength`]. The nonlinear unified criterion (s = 1) is fitted by
//! a grid search on b ∈ [0, 1] (step 0.01) with Nelder–Mead on (σc, m) at each b, then a final
//! Nelder–Mead polish of (σc, m) at the best b; Hoek–Brown is the same at b = 0. The linear
//! forms are linear least squares in (σc, k) at each b (b = 0: Mohr–Coulomb). Units are those
//! of the data (MPa for the CSV).

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DVector;
use saxum_core::strength::nonlinear_unified_strength;
pub use saxum_core::strength::{check_point, check_points, parse_csv, read_csv, TrueTriaxialPoint};

/// Result of a nonlinear (Hoek–Brown-type) fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearFit {
    /// Weight b of σ2.
    pub b: f64,
    /// σc (data unit).
    pub sigma_c: f64,
    /// Hoek–Brown m.
    pub m: f64,
    /// RMS misfit on σ1 (data unit).
    pub rms: f64,
}

/// Result of a linear (Mohr–Coulomb / linear unified) fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    /// Weight b of σ2.
    pub b: f64,
    /// σc (data unit).
    pub sigma_c: f64,
    /// Friction angle φ (degrees), from k = (1 + sin φ)/(1 − sin φ).
    pub friction_deg: f64,
    /// RMS misfit on σ1 (data unit).
    pub rms: f64,
}

/// All fits of [`fit_all`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// Nonlinear unified criterion, b free, s = 1.
    pub nonlinear_unified: NonlinearFit,
    /// Hoek–Brown (nonlinear unified with b = 0), s = 1.
    pub hoek_brown: NonlinearFit,
    /// Linear unified criterion, b free.
    pub linear_unified: LinearFit,
    /// Mohr–Coulomb (linear unified with b = 0).
    pub mohr_coulomb: LinearFit,
}

/// RMS misfit on σ1 of the nonlinear unified criterion.
pub fn rms_nonlinear(data: &[TrueTriaxialPoint], b: f64, sigma_c: f64, m: f64, s: f64) -> f64 {
    let ss: f64 = data
        .iter()
        .map(|p| {
            let e = nonlinear_unified_strength(p.s2, p.s3, sigma_c, m, s, b) - p.s1;
            e * e
        })
        .sum();
    (ss / data.len() as f64).sqrt()
}

/// The objective of [`nelder_mead`] as an argmin cost function.
struct Objective<F>(F);

impl<F: Fn([f64; 2]) -> f64> CostFunction for Objective<F> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, p: &DVector<f64>) -> Result<f64, ArgminError> {
        Ok((self.0)([p[0], p[1]]))
    }
}

/// Nelder–Mead minimisation (Nelder & Mead 1965; argmin's solver, standard coefficients
/// α = 1, γ = 2, ρ = σ = ½) in two variables from the simplex `x0`, `x0 + step[0]·e0`,
/// `x0 + step[1]·e1`, for at most `iters` iterations or until the standard deviation of the
/// simplex's values is below 1e-12·(1 + |f(x0)|). Returns the best vertex and its value
/// (`x0` and `f(x0)` when the solver fails).
pub fn nelder_mead(
    f: impl Fn([f64; 2]) -> f64,
    x0: [f64; 2],
    step: [f64; 2],
    iters: usize,
) -> ([f64; 2], f64) {
    let v = |a: [f64; 2]| DVector::from_vec(a.to_vec());
    let f0 = f(x0);
    let simplex = vec![
        v(x0),
        v([x0[0] + step[0], x0[1]]),
        v([x0[0], x0[1] + step[1]]),
    ];
    let tol = 1e-12 * (1.0 + if f0.is_finite() { f0.abs() } else { 0.0 });
    let run = NelderMead::new(simplex)
        .with_sd_tolerance(tol)
        .and_then(|solver| {
            Executor::new(Objective(&f), solver)
                .configure(|s| s.max_iters(iters as u64))
                .run()
        });
    match run {
        Ok(res) => match res.state().get_best_param() {
            Some(p) => ([p[0], p[1]], res.state().get_best_cost()),
            None => (x0, f0),
        },
        Err(_) => (x0, f0),
    }
}

fn fit_nonlinear_at(data: &[TrueTriaxialPoint], b: f64, x0: [f64; 2]) -> NonlinearFit {
    let f = |x: [f64; 2]| {
        if x[0] <= 0.0 || x[1] <= 0.0 {
            return f64::INFINITY;
        }
        rms_nonlinear(data, b, x[0], x[1], 1.0)
    };
    let (x, _) = nelder_mead(f, x0, [0.2 * x0[0], 0.2 * x0[1]], 2000);
    let (x, rms) = nelder_mead(f, x, [0.02 * x[0], 0.02 * x[1]], 2000);
    NonlinearFit {
        b,
        sigma_c: x[0],
        m: x[1],
        rms,
    }
}

fn start(data: &[TrueTriaxialPoint]) -> [f64; 2] {
    // σc from the lowest-confinement test, m ≈ 10 (typical of dolomite).
    let lo = data
        .iter()
        .min_by(|a, b| a.s3.total_cmp(&b.s3))
        .map(|p| p.s1)
        .unwrap_or(100.0);
    [0.5 * lo, 10.0]
}

/// Hoek–Brown fit (b = 0, s = 1).
pub fn fit_hoek_brown(data: &[TrueTriaxialPoint]) -> NonlinearFit {
    fit_nonlinear_at(data, 0.0, start(data))
}

/// Nonlinear unified fit (b ∈ [0, 1] by grid search, s = 1).
pub fn fit_nonlinear_unified(data: &[TrueTriaxialPoint]) -> NonlinearFit {
    let x0 = start(data);
    let mut best = fit_nonlinear_at(data, 0.0, x0);
    let mut prev = [best.sigma_c, best.m];
    for k in 1..=100 {
        let b = k as f64 / 100.0;
        let r = fit_nonlinear_at(data, b, prev);
        prev = [r.sigma_c, r.m];
        if r.rms < best.rms {
            best = r;
        }
    }
    fit_nonlinear_at(data, best.b, [best.sigma_c, best.m])
}

fn fit_linear_at(data: &[TrueTriaxialPoint], b: f64) -> LinearFit {
    // σ1 = min(σc + k·X, (1+b)(σc + kσ3) − bσ2) is piecewise linear in (σc, k); fit by
    // Nelder–Mead from the least-squares line of branch 1.
    let f = |x: [f64; 2]| {
        if x[1] < 1.0 {
            return f64::INFINITY;
        }
        let ss: f64 = data
            .iter()
            .map(|p| {
                let x1 = (b * p.s2 + p.s3) / (1.0 + b);
                let a = x[0] + x[1] * x1;
                let c = (1.0 + b) * (x[0] + x[1] * p.s3) - b * p.s2;
                let e = a.min(c) - p.s1;
                e * e
            })
            .sum();
        (ss / data.len() as f64).sqrt()
    };
    // Linear regression of σ1 on σ3 as a start.
    let n = data.len() as f64;
    let (mx, my) = (
        data.iter().map(|p| p.s3).sum::<f64>() / n,
        data.iter().map(|p| p.s1).sum::<f64>() / n,
    );
    let sxy: f64 = data.iter().map(|p| (p.s3 - mx) * (p.s1 - my)).sum();
    let sxx: f64 = data.iter().map(|p| (p.s3 - mx).powi(2)).sum();
    let k0 = (sxy / sxx).max(1.5);
    let x0 = [my - k0 * mx, k0];
    let (x, _) = nelder_mead(f, x0, [0.1 * x0[0].abs().max(1.0), 0.2], 3000);
    let (x, rms) = nelder_mead(f, x, [0.01 * x[0].abs().max(1.0), 0.02], 3000);
    let sphi = (x[1] - 1.0) / (x[1] + 1.0);
    LinearFit {
        b,
        sigma_c: x[0],
        friction_deg: sphi.asin().to_degrees(),
        rms,
    }
}

/// Mohr–Coulomb fit (linear unified, b = 0).
pub fn fit_mohr_coulomb(data: &[TrueTriaxialPoint]) -> LinearFit {
    fit_linear_at(data, 0.0)
}

/// Linear unified fit (b ∈ [0, 1] by grid search).
pub fn fit_linear_unified(data: &[TrueTriaxialPoint]) -> LinearFit {
    (0..=100)
        .map(|k| fit_linear_at(data, k as f64 / 100.0))
        .min_by(|a, b| a.rms.total_cmp(&b.rms))
        .expect("non-empty grid")
}

/// All four fits.
pub fn fit_all(data: &[TrueTriaxialPoint]) -> FitReport {
    FitReport {
        nonlinear_unified: fit_nonlinear_unified(data),
        hoek_brown: fit_hoek_brown(data),
        linear_unified: fit_linear_unified(data),
        mohr_coulomb: fit_mohr_coulomb(data),
    }
}

#[cfg(test)]
mod checks {
    use super::*;

    #[test]
    fn bad_failure_data_is_refused_with_its_line() {
        let e = parse_csv("sigma3,sigma2,sigma1\n0,0,100\n5,5,NaN\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("non-finite"), "{e}");
        let e = parse_csv("0,0,100\n10,250,200\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("major stress"), "{e}");
        let e = parse_csv("-10,-10,-5\n").unwrap_err();
        assert!(e.contains("must be > 0"), "{e}");
        let four_same = "5,5,120\n5,5,120\n5,5,120\n5,5,120\n";
        let e = parse_csv(four_same).unwrap_err();
        assert!(e.contains("1 confinement"), "{e}");
        assert_eq!(parse_csv("0,0,100\n5,5,140\n10,20,190\n").unwrap().len(), 3);
    }
}
