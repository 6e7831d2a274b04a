//! The optimiser of `saxum calibrate`: Levenberg–Marquardt on log-parameters with a
//! physics-based first Jacobian, Broyden updates after every evaluation, and
//! finite-difference sensitivities (one batch of parallel evaluations) whenever a step fails.
//!
//! Unknowns are z = ln p, projected onto the box [ln min, ln max]. Residuals are scaled by
//! the caller so that the targets are met when |r_i| ≤ w_i for every i (`saxum calibrate`:
//! w·ln(value/target)/ln(1 + tol), or w·(value − target)/tol). The cost is ½‖r‖².
//!
//! One step solves the damped linear model (Marquardt 1963)
//!
//! min_δ ‖r + J δ‖² + λ ‖D δ‖²,   D² = diag(JᵀJ),
//!
//! as a least-squares problem with the stacked residual [r + Jδ; √λ D δ], by one iteration of
//! argmin's Gauss–Newton solver from δ = 0 (the model is linear in δ, so one Gauss–Newton
//! iteration is its exact minimiser). A step that lowers the cost is taken and λ shrinks
//! (÷3); one that does not is refused and λ grows (×4). Either way the step's secant updates
//! the Jacobian (Broyden 1965: J ← J + (Δr − J Δz) Δzᵀ / ΔzᵀΔz). After a refused step the
//! Jacobian is measured again at the best point by forward differences, z_j + h (backward
//! when that leaves the box), when it is not fresh already and the budget allows.

use argmin::core::{Error as ArgminError, Executor, Jacobian, Operator, State};
use argmin::solver::gaussnewton::GaussNewton;
use nalgebra::{DMatrix, DVector};

/// What an evaluation was for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The starting point.
    Start,
    /// A Levenberg–Marquardt step (the first uses the physics-based Jacobian).
    Step,
    /// A finite-difference point for parameter j.
    Sensitivity(usize),
    /// The best point run at every envelope point (after the search).
    Confirm,
}

impl Kind {
    /// Short name in tables.
    pub fn label(self) -> String {
        match self {
            Kind::Start => "start".into(),
            Kind::Step => "step".into(),
            Kind::Sensitivity(j) => format!("sensitivity {j}"),
            Kind::Confirm => "confirm".into(),
        }
    }
}

/// Evaluates points of the parameter space.
pub trait Evaluate {
    /// Residual vectors at the points `zs` (ln-parameters), evaluated together (in parallel
    /// where possible); None for a point whose evaluation gave no value.
    fn evaluate(
        &mut self,
        zs: &[DVector<f64>],
        kinds: &[Kind],
    ) -> Result<Vec<Option<DVector<f64>>>, String>;
}

/// Settings of [`minimise`].
#[derive(Debug, Clone)]
pub struct Options {
    /// Most evaluations.
    pub max_evaluations: usize,
    /// Finite-difference step in z.
    pub fd_step: f64,
    /// Lower bounds of z.
    pub lo: DVector<f64>,
    /// Upper bounds of z.
    pub hi: DVector<f64>,
    /// Weights w_i: converged when |r_i| ≤ w_i for every i outside the groups.
    pub weights: DVector<f64>,
    /// Groups of residuals met together: a group is met when the root mean square of its
    /// r_i/w_i is at most 1 (an envelope's points), not each of them.
    pub groups: Vec<Vec<usize>>,
}

/// One evaluation of the search.
#[derive(Debug, Clone)]
pub struct Record {
    /// The point (ln-parameters).
    pub z: DVector<f64>,
    /// Its residuals (None: no value).
    pub r: Option<DVector<f64>>,
    /// What it was for.
    pub kind: Kind,
    /// Iteration (0 for the start; a step and the sensitivities before it share one).
    pub iteration: usize,
    /// Whether it became the best point.
    pub accepted: bool,
}

/// Why the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Every target met.
    Converged,
    /// The budget of evaluations is spent.
    Budget,
    /// No step lowers the cost with a fresh Jacobian (damping exhausted, or every step
    /// stays on the box).
    Stalled,
}

/// The result of [`minimise`].
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Every evaluation, in order.
    pub records: Vec<Record>,
    /// Index of the best record.
    pub best: usize,
    /// Why it ended.
    pub end: End,
}

/// ½‖r‖² (∞ for a failed evaluation).
pub fn cost(r: &Option<DVector<f64>>) -> f64 {
    match r {
        Some(r) if r.iter().all(|x| x.is_finite()) => 0.5 * r.norm_squared(),
        _ => f64::INFINITY,
    }
}

/// Whether every target is met: |r_i| ≤ w_i outside the groups, RMS of r_i/w_i ≤ 1 within
/// each group.
pub fn met(r: &Option<DVector<f64>>, w: &DVector<f64>, groups: &[Vec<usize>]) -> bool {
    let Some(r) = r.as_ref() else {
        return false;
    };
    let grouped = |i: usize| groups.iter().any(|g| g.contains(&i));
    let single = (0..r.len())
        .filter(|&i| !grouped(i))
        .all(|i| r[i].abs() <= w[i]);
    single
        && groups.iter().all(|g| {
            let ms: f64 = g.iter().map(|&i| (r[i] / w[i]).powi(2)).sum::<f64>();
            g.is_empty() || (ms / g.len() as f64).sqrt() <= 1.0
        })
}

/// The damped linear model of one Levenberg–Marquardt step, as an argmin problem in δ.
struct Damped {
    r: DVector<f64>,
    j: DMatrix<f64>,
    /// √λ · D (diagonal).
    d: DVector<f64>,
}

impl Damped {
    fn stacked(&self) -> DMatrix<f64> {
        let (m, n) = self.j.shape();
        let mut a = DMatrix::zeros(m + n, n);
        a.view_mut((0, 0), (m, n)).copy_from(&self.j);
        for k in 0..n {
            a[(m + k, k)] = self.d[k];
        }
        a
    }
}

impl Operator for Damped {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, delta: &DVector<f64>) -> Result<DVector<f64>, ArgminError> {
        let m = self.r.len();
        let mut out = DVector::zeros(m + delta.len());
        out.rows_mut(0, m).copy_from(&(&self.r + &self.j * delta));
        out.rows_mut(m, delta.len())
            .copy_from(&self.d.component_mul(delta));
        Ok(out)
    }
}

impl Jacobian for Damped {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, _: &DVector<f64>) -> Result<DMatrix<f64>, ArgminError> {
        Ok(self.stacked())
    }
}

/// The Levenberg–Marquardt step δ at residuals `r` with Jacobian `j` and damping `lambda`
/// (see the module docs).
pub fn lm_step(r: &DVector<f64>, j: &DMatrix<f64>, lambda: f64) -> Result<DVector<f64>, String> {
    let n = j.ncols();
    let jtj = j.transpose() * j;
    let top = (0..n).map(|k| jtj[(k, k)]).fold(0.0f64, f64::max);
    let floor = (1e-9 * top).max(1e-12);
    let d = DVector::from_iterator(n, (0..n).map(|k| (lambda * jtj[(k, k)].max(floor)).sqrt()));
    let problem = Damped {
        r: r.clone(),
        j: j.clone(),
        d,
    };
    let res = Executor::new(problem, GaussNewton::<f64>::new())
        .configure(|s| s.param(DVector::zeros(n)).max_iters(1))
        .run()
        .map_err(|e| format!("the Levenberg–Marquardt step cannot be solved: {e}"))?;
    res.state()
        .get_param()
        .cloned()
        .filter(|d| d.iter().all(|x| x.is_finite()))
        .ok_or_else(|| "the Levenberg–Marquardt step is not finite".to_string())
}

/// Broyden's rank-one update of `j` with the secant (Δz, Δr).
pub fn broyden(j: &mut DMatrix<f64>, dz: &DVector<f64>, dr: &DVector<f64>) {
    let nn = dz.norm_squared();
    if nn > 0.0 && dr.iter().all(|x| x.is_finite()) {
        let u = (dr - &*j * dz) / nn;
        *j += u * dz.transpose();
    }
}

/// `z` projected onto the box.
pub fn project(z: &DVector<f64>, lo: &DVector<f64>, hi: &DVector<f64>) -> DVector<f64> {
    DVector::from_iterator(
        z.len(),
        z.iter()
            .zip(lo.iter().zip(hi.iter()))
            .map(|(x, (l, h))| x.clamp(*l, *h)),
    )
}

/// Smallest and largest damping tried.
const LAMBDA_MIN: f64 = 1e-4;
const LAMBDA_MAX: f64 = 1e4;

/// Runs the search from `z0` (see the module docs); `prior` gives the first Jacobian from
/// the starting point and its residuals.
pub fn minimise(
    ev: &mut impl Evaluate,
    z0: DVector<f64>,
    prior: impl Fn(&DVector<f64>, &DVector<f64>) -> DMatrix<f64>,
    o: &Options,
) -> Result<Outcome, String> {
    let n = z0.len();
    let z0 = project(&z0, &o.lo, &o.hi);
    let r0 = ev
        .evaluate(std::slice::from_ref(&z0), &[Kind::Start])?
        .remove(0);
    let mut records = vec![Record {
        z: z0.clone(),
        r: r0.clone(),
        kind: Kind::Start,
        iteration: 0,
        accepted: true,
    }];
    let Some(r0v) = r0 else {
        return Err("the starting point gave no value for some target (see its runs' logs)".into());
    };
    let mut j = prior(&z0, &r0v);
    let mut best = 0usize;
    let mut fresh = false;
    let mut lambda = LAMBDA_MIN;
    let mut iteration = 1;
    let end = loop {
        let (bz, br) = (
            records[best].z.clone(),
            records[best].r.clone().unwrap_or_default(),
        );
        if met(&records[best].r, &o.weights, &o.groups) {
            break End::Converged;
        }
        if records.len() >= o.max_evaluations {
            break End::Budget;
        }
        let z = project(&(&bz + lm_step(&br, &j, lambda)?), &o.lo, &o.hi);
        let moved = (&z - &bz).amax() > 1e-4;
        if moved {
            let r = ev
                .evaluate(std::slice::from_ref(&z), &[Kind::Step])?
                .remove(0);
            if let Some(rv) = &r {
                broyden(&mut j, &(&z - &bz), &(rv - &br));
            }
            let better = cost(&r) < cost(&records[best].r);
            records.push(Record {
                z,
                r,
                kind: Kind::Step,
                iteration,
                accepted: better,
            });
            iteration += 1;
            if better {
                best = records.len() - 1;
                lambda = (lambda / 3.0).max(LAMBDA_MIN);
                fresh = false;
                continue;
            }
        }
        lambda *= 4.0;
        if fresh {
            if lambda > LAMBDA_MAX || !moved {
                break End::Stalled;
            }
            continue;
        }
        // Measure the Jacobian at the best point.
        if records.len() + n > o.max_evaluations {
            break End::Budget;
        }
        let pts: Vec<DVector<f64>> = (0..n)
            .map(|k| {
                let mut p = bz.clone();
                p[k] = if bz[k] + o.fd_step <= o.hi[k] {
                    bz[k] + o.fd_step
                } else {
                    bz[k] - o.fd_step
                };
                project(&p, &o.lo, &o.hi)
            })
            .collect();
        let kinds: Vec<Kind> = (0..n).map(Kind::Sensitivity).collect();
        let rs = ev.evaluate(&pts, &kinds)?;
        for (k, (p, r)) in pts.into_iter().zip(rs).enumerate() {
            let h = p[k] - bz[k];
            if let Some(rv) = &r {
                if h != 0.0 {
                    j.set_column(k, &((rv - &br) / h));
                }
            }
            records.push(Record {
                z: p,
                r,
                kind: Kind::Sensitivity(k),
                iteration,
                accepted: false,
            });
        }
        fresh = true;
        lambda = LAMBDA_MIN;
    };
    Ok(Outcome { records, best, end })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An analytic "material": E = Y·(2 + 3α)/(4 + α), ν = (1 − α)/(4 + α),
    /// UCS = 0.9·√(t c), UTS = t — the laws the physics step assumes, perturbed by a cross
    /// term so the prior Jacobian is only approximate.
    struct Analytic {
        target: [f64; 4],
        tol: [f64; 4],
        calls: usize,
    }

    impl Analytic {
        fn values(z: &DVector<f64>) -> [f64; 4] {
            let (y, a, t, c) = (z[0].exp(), z[1].exp(), z[2].exp(), z[3].exp());
            [
                y * (2.0 + 3.0 * a) / (4.0 + a) * (1.0 + 0.1 * (t / 1e7).ln()),
                (1.0 - a) / (4.0 + a) * 1.1,
                0.9 * (t * c).sqrt() * (1.0 + 0.2 * a),
                t * (1.0 + 0.05 * (c / 1e8).ln()),
            ]
        }
        fn residual(&self, z: &DVector<f64>) -> DVector<f64> {
            let v = Self::values(z);
            DVector::from_iterator(
                4,
                (0..4).map(|i| match i {
                    1 => (v[i] - self.target[i]) / self.tol[i],
                    _ => (v[i] / self.target[i] - 1.0) / self.tol[i],
                }),
            )
        }
    }

    impl Evaluate for Analytic {
        fn evaluate(
            &mut self,
            zs: &[DVector<f64>],
            _: &[Kind],
        ) -> Result<Vec<Option<DVector<f64>>>, String> {
            self.calls += zs.len();
            Ok(zs.iter().map(|z| Some(self.residual(z))).collect())
        }
    }

    fn options(max: usize) -> Options {
        Options {
            max_evaluations: max,
            fd_step: 0.15,
            lo: DVector::from_vec(vec![1e9f64.ln(), 0.02f64.ln(), 1e5f64.ln(), 1e6f64.ln()]),
            hi: DVector::from_vec(vec![1e12f64.ln(), 1.0f64.ln(), 1e9f64.ln(), 1e10f64.ln()]),
            weights: DVector::from_element(4, 1.0),
            groups: Vec::new(),
        }
    }

    /// The physics prior of `saxum calibrate` for this problem (E ∝ Y, ν(α), UTS ∝ t,
    /// UCS ∝ √(tc)), as d r / d z at the start.
    fn prior(m: &Analytic) -> impl Fn(&DVector<f64>, &DVector<f64>) -> DMatrix<f64> + '_ {
        |z, _r| {
            let v = Analytic::values(z);
            let a = z[1].exp();
            let mut j = DMatrix::zeros(4, 4);
            let rel = |i: usize| v[i] / m.target[i] / m.tol[i];
            j[(0, 0)] = rel(0);
            j[(0, 1)] = rel(0) * a * (3.0 / (2.0 + 3.0 * a) - 1.0 / (4.0 + a));
            j[(1, 1)] = v[1] / ((1.0 - a) / (4.0 + a)) * a * (-5.0 / (4.0 + a).powi(2)) / m.tol[1];
            j[(2, 2)] = 0.5 * rel(2);
            j[(2, 3)] = 0.5 * rel(2);
            j[(3, 2)] = rel(3);
            j
        }
    }

    /// From a poor start (every parameter ×2 or ×0.5 of the solution's neighbourhood) the
    /// search meets four targets to 1% within a small budget, and it reports the truth
    /// (the best record meets every target).
    #[test]
    fn lm_meets_analytic_targets_from_a_poor_start() {
        let m = Analytic {
            target: [11e9, 0.18, 91.3e6, 9.2e6],
            tol: [0.01, 0.003, 0.01, 0.01],
            calls: 0,
        };
        let z0 = DVector::from_vec(vec![32e9f64.ln(), 0.25f64.ln(), 5e6f64.ln(), 2e8f64.ln()]);
        let pr = prior(&m);
        let mut ev = Analytic {
            target: m.target,
            tol: m.tol,
            calls: 0,
        };
        let out = minimise(&mut ev, z0, pr, &options(30)).unwrap();
        assert_eq!(out.end, End::Converged, "{:#?}", out.records.last());
        let best = &out.records[out.best];
        assert!(met(&best.r, &options(1).weights, &[]));
        let r = m.residual(&best.z);
        assert!(r.amax() <= 1.0, "{r}");
        assert!(ev.calls <= 30 && ev.calls == out.records.len());
    }

    /// A target the model cannot reach (ν above its bound 0.25·1.1) ends the search as
    /// stalled or out of budget, never as converged, and the best point is the closest
    /// reachable ν (α at its lower bound).
    #[test]
    fn an_unreachable_target_is_not_reported_met() {
        let m = Analytic {
            target: [11e9, 0.35, 91.3e6, 9.2e6],
            tol: [0.01, 0.003, 0.01, 0.01],
            calls: 0,
        };
        let z0 = DVector::from_vec(vec![16e9f64.ln(), 0.5f64.ln(), 10e6f64.ln(), 1e8f64.ln()]);
        let mut ev = Analytic {
            target: m.target,
            tol: m.tol,
            calls: 0,
        };
        let out = minimise(&mut ev, z0, prior(&m), &options(40)).unwrap();
        assert_ne!(out.end, End::Converged);
        let nu = Analytic::values(&out.records[out.best].z)[1];
        assert!(nu > 0.25, "best ν {nu}");
    }

    /// A group is met on its RMS: one residual beyond its weight does not fail it when the
    /// group's RMS is within 1; a single target still must be within its own weight.
    #[test]
    fn groups_are_met_on_their_rms() {
        let w = DVector::from_element(4, 1.0);
        let r = Some(DVector::from_vec(vec![0.5, 1.3, 0.4, 0.2]));
        assert!(!met(&r, &w, &[]));
        assert!(met(&r, &w, &[vec![1, 2, 3]]));
        assert!(!met(&r, &w, &[vec![1]]));
        let far = Some(DVector::from_vec(vec![1.2, 0.1, 0.1, 0.1]));
        assert!(!met(&far, &w, &[vec![1, 2, 3]]));
    }

    #[test]
    fn broyden_update_satisfies_the_secant() {
        let mut j = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        let dz = DVector::from_vec(vec![0.3, -0.1]);
        let dr = DVector::from_vec(vec![1.0, 0.5]);
        broyden(&mut j, &dz, &dr);
        assert!((&j * &dz - &dr).amax() < 1e-12);
    }

    /// Undamped, the step solves J δ = −r; heavy damping shortens it.
    #[test]
    fn lm_step_is_gauss_newton_undamped_and_shorter_damped() {
        let j = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 0.5, 3.0]);
        let r = DVector::from_vec(vec![1.0, -2.0]);
        let d = lm_step(&r, &j, 1e-12).unwrap();
        assert!((&j * &d + &r).amax() < 1e-9, "{d}");
        let dd = lm_step(&r, &j, 10.0).unwrap();
        assert!(dd.norm() < 0.5 * d.norm());
    }
}
