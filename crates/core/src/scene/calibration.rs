//! Calibration files: base scenes (one per test kind), macroscopic targets measured on them,
//! the micro-parameters to vary with their bounds, and a budget of simulations; `saxum
//! calibrate` fits the parameters to the targets.
//!
//! ```ron
//! Calibration(
//!     name: "andesite-dem",
//!     tests: [
//!         Test(name: "ucs", scene: "../andesite-ucs-dem-smoke.ron"),
//!         Test(name: "tension", scene: "../andesite-tension-dem.ron",
//!              sets: ["specimen.count=2000", "loading.grip=0.2"]),
//!     ],
//!     targets: [
//!         Target(test: "ucs", quantity: Young, value: 11e9, tolerance: Relative(0.05)),
//!         Target(test: "ucs", quantity: Poisson, value: 0.18, tolerance: Absolute(0.03)),
//!         Target(test: "ucs", quantity: Strength, value: 91.3e6, tolerance: Relative(0.05)),
//!         Target(test: "tension", quantity: Strength, value: 9.2e6, tolerance: Relative(0.05)),
//!     ],
//!     parameters: [
//!         Parameter(path: "method.young", start: 32e9, min: 1e9, max: 200e9, law: Stiffness),
//!         Parameter(path: "method.stiffness_ratio", start: 0.25, min: 0.02, max: 1.0,
//!                   law: StiffnessRatio),
//!         Parameter(path: "method.tensile_strength", start: 5e6, min: 0.5e6, max: 100e6,
//!                   law: TensileStrength),
//!         Parameter(path: "method.cohesion", start: 200e6, min: 5e6, max: 2e9, law: Cohesion),
//!     ],
//!     budget: 25,            // simulations (one evaluation runs every test: 2 here)
//!     jobs: 2,               // simulations at a time
//! )
//! ```
//!
//! Every parameter is varied as its logarithm, inside `[min, max]` (both > 0). A target's
//! `quantity` is read from the curve analysis of its test's run: `Young` the tangent modulus
//! E, `Poisson` ν, `Strength` the peak of the loading stress (σ1 − σ3: the UCS or triaxial
//! strength in compression, the UTS in tension). Its error is relative (value/target − 1)
//! under `Relative(tol)` and absolute (value − target) under `Absolute(tol)`; it is met when
//! |error| ≤ tol. A parameter's `law` names the physics the first step assumes
//! (`saxum::calibrate` module docs); `None` leaves it to the measured sensitivities.

use super::validate;
use super::{SceneError, Validator};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One test kind: a base scene (relative to the calibration file) and overrides for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Test")]
pub struct CalibrationTest {
    /// Short name, used by the targets and as a folder name.
    pub name: String,
    /// The scene file, relative to the calibration file.
    pub scene: String,
    /// `--set` overrides applied to this test's scene before the parameters.
    #[serde(default)]
    pub sets: Vec<String>,
}

/// A macroscopic quantity of a run's curve analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Quantity {
    /// Young's modulus E (Pa), tangent over 10–50% of the peak.
    Young,
    /// Poisson's ratio ν.
    Poisson,
    /// Peak loading stress (Pa): σ1 − σ3 at the peak in compression (UCS, triaxial
    /// strength), −σ1 at the peak in tension (UTS).
    Strength,
    /// The major principal stress σ1 at the peak (Pa, compression positive): the quantity of
    /// a triaxial or true-triaxial failure point.
    Sigma1,
}

impl Quantity {
    /// Short name in tables (`E`, `nu`, `strength`).
    pub fn key(self) -> &'static str {
        match self {
            Quantity::Young => "E",
            Quantity::Poisson => "nu",
            Quantity::Strength => "strength",
            Quantity::Sigma1 => "sigma1",
        }
    }
}

/// How far a target may be missed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Tolerance {
    /// |value/target − 1| ≤ tol.
    Relative(f64),
    /// |value − target| ≤ tol (in the quantity's unit).
    Absolute(f64),
}

impl Tolerance {
    /// The tolerance value.
    pub fn value(self) -> f64 {
        match self {
            Tolerance::Relative(t) | Tolerance::Absolute(t) => t,
        }
    }
    /// The error of `value` against `target` in this tolerance's sense.
    pub fn error(self, value: f64, target: f64) -> f64 {
        match self {
            Tolerance::Relative(_) => value / target - 1.0,
            Tolerance::Absolute(_) => value - target,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// One target: a quantity of one test's run, its lab value, tolerance and weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// The test whose run measures it.
    pub test: String,
    /// The quantity.
    pub quantity: Quantity,
    /// The lab value (SI units; compression positive, a UTS positive).
    pub value: f64,
    /// How far it may be missed.
    pub tolerance: Tolerance,
    /// Weight in the least-squares cost (default 1): residual = weight · error / tolerance.
    #[serde(default = "one")]
    pub weight: f64,
}

/// The physics a parameter follows, for the first (physics-based) step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Law {
    /// No assumed law: only measured sensitivities move it.
    #[default]
    None,
    /// A contact stiffness (DEM `young`, GPD `young`): E ∝ it.
    Stiffness,
    /// The tangential-to-normal stiffness ratio α of bonded spheres: ν = (1 − α)/(4 + α) and
    /// E ∝ (2 + 3α)/(4 + α) (random packings, Liao et al. 1997).
    StiffnessRatio,
    /// A bond tensile strength: UTS ∝ it, UCS ∝ its square root.
    TensileStrength,
    /// A bond cohesion (shear strength): UCS ∝ its square root.
    Cohesion,
    /// A continuum Poisson's ratio (GPD `poisson`): the specimen's ν ∝ it.
    Poisson,
    /// A parameter of a continuum method's strength criterion (GPD `method.criterion.sigma_c`,
    /// `.m`, `.b`, ...): a strength of a compression test changes as the scene's own
    /// criterion at the test's σ2, σ3 does (the homogeneous specimen follows its criterion,
    /// and Weibull heterogeneity scales it down by a factor that depends little on the
    /// confinement).
    Criterion,
}

/// One parameter to vary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Dotted `--set` path of the scene value (`method.young`), applied to every test.
    pub path: String,
    /// Starting value (> 0).
    pub start: f64,
    /// Lower bound (> 0).
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// The physics of the first step.
    #[serde(default)]
    pub law: Law,
    /// RON text of the scene value with `{}` where the number goes, for a number inside an
    /// enum (`"Coordination({})"` for `method.interaction`); default: the number itself.
    #[serde(default)]
    pub template: Option<String>,
    /// Scene values that follow this parameter in fixed proportion (a tensile strength kept
    /// at a fixed ratio to σc): each is set to `ratio` × the parameter's value.
    #[serde(default)]
    pub ties: Vec<Tie>,
}

/// A scene value tied to a parameter: `path` = `ratio` × the parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tie {
    /// Dotted `--set` path of the tied value.
    pub path: String,
    /// Its ratio to the parameter (> 0).
    pub ratio: f64,
}

impl Parameter {
    /// The last component of its path (`young`): its name in tables and folder names.
    pub fn short(&self) -> &str {
        self.path.trim().rsplit('.').next().unwrap_or("")
    }

    /// The `--set` override `path=value` that puts `v` in the scene (through the template).
    pub fn set(&self, v: f64) -> String {
        let num = format!("{v:e}");
        let value = match &self.template {
            Some(t) => t.replacen("{}", &num, 1),
            None => num,
        };
        format!("{}={value}", self.path.trim())
    }

    /// Every `--set` override of value `v`: the parameter's, then its ties'.
    pub fn sets(&self, v: f64) -> Vec<String> {
        let mut out = vec![self.set(v)];
        out.extend(
            self.ties
                .iter()
                .map(|t| format!("{}={:e}", t.path.trim(), t.ratio * v)),
        );
        out
    }
}

/// Failure points of a triaxial or true-triaxial envelope, (σ3, σ2, σ1) compression positive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum EnvelopePoints {
    /// A `sigma3,sigma2,sigma1` CSV file in **MPa** (lines starting with `#` and the header
    /// skipped), relative to the calibration file: lab tests at failure.
    Csv(String),
    /// Points (σ3, σ2, σ1) in Pa.
    Points(Vec<(f64, f64, f64)>),
    /// A Hoek–Brown envelope σ1 = σ3 + √(m σc σ3 + s σc²) (Pa) at each σ3 (σ2 = σ3).
    HoekBrown {
        /// σc (Pa).
        sigma_c: f64,
        /// m.
        m: f64,
        /// s (default 1: intact rock).
        #[serde(default = "one")]
        s: f64,
        /// Confinements σ3 (Pa).
        sigma3: Vec<f64>,
    },
    /// A Mohr–Coulomb envelope σ1 = 2c cos φ/(1 − sin φ) + σ3 (1 + sin φ)/(1 − sin φ) (Pa) at
    /// each σ3 (σ2 = σ3).
    MohrCoulomb {
        /// Cohesion c (Pa).
        cohesion: f64,
        /// Friction angle φ (degrees).
        friction_deg: f64,
        /// Confinements σ3 (Pa).
        sigma3: Vec<f64>,
    },
}

/// A strength envelope as targets: one test per failure point, the envelope scene at that
/// point's σ3 (and σ2), its target the point's σ1.
///
/// Point k is test `p{k}` (k from 0, in the order of `points`) with the sets
/// `loading.sigma3`, `loading.sigma2` (TrueTriaxial loading; σ2 below σ3, as lab series at
/// σ2 ≈ σ3 report, is simulated at σ2 = σ3) or `loading.confining` (Triaxial loading; the
/// point's σ2 must equal its σ3), after `sets`. Its target is `Sigma1` with a relative
/// tolerance `rms` and weight `weight`. The envelope is met when the root mean square of
/// ln(σ1_sim/σ1_lab) over the simulated points is at most ln(1 + rms) (≈ an RMS relative
/// error of `rms`), not point by point.
///
/// The iterations simulate the points listed in `fit` (all when empty); at the end the best
/// parameters are run at every point and the envelope's RMS over all of them is reported
/// (`envelope.md`, `figures/envelope.png`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// The scene of every point, relative to the calibration file (triaxial or
    /// true-triaxial loading).
    pub scene: String,
    /// `--set` overrides applied to the scene before the point's stresses.
    #[serde(default)]
    pub sets: Vec<String>,
    /// The failure points.
    pub points: EnvelopePoints,
    /// Points (indices into `points`) simulated by the iterations; empty: every point.
    #[serde(default)]
    pub fit: Vec<usize>,
    /// RMS relative error of σ1 at which the envelope is met (0.10: 10%).
    pub rms: f64,
    /// Weight of each point's residual in the least-squares cost (default 1).
    #[serde(default = "one")]
    pub weight: f64,
}

/// One failure point of an envelope (Pa, compression positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopePoint {
    /// σ3.
    pub s3: f64,
    /// σ2.
    pub s2: f64,
    /// σ1 at failure.
    pub s1: f64,
}

impl EnvelopePoints {
    /// The points (Pa), the CSV read relative to `dir`.
    pub fn resolve(&self, dir: &Path) -> Result<Vec<EnvelopePoint>, String> {
        let pts: Vec<EnvelopePoint> = match self {
            EnvelopePoints::Csv(f) => {
                let path = dir.join(f.trim());
                crate::strength::read_csv(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?
                    .iter()
                    .map(|p| EnvelopePoint {
                        s3: p.s3 * 1e6,
                        s2: p.s2 * 1e6,
                        s1: p.s1 * 1e6,
                    })
                    .collect()
            }
            EnvelopePoints::Points(v) => v
                .iter()
                .map(|&(s3, s2, s1)| EnvelopePoint { s3, s2, s1 })
                .collect(),
            EnvelopePoints::HoekBrown {
                sigma_c,
                m,
                s,
                sigma3,
            } => sigma3
                .iter()
                .map(|&s3| EnvelopePoint {
                    s3,
                    s2: s3,
                    s1: crate::strength::nonlinear_unified_strength(s3, s3, *sigma_c, *m, *s, 0.0),
                })
                .collect(),
            EnvelopePoints::MohrCoulomb {
                cohesion,
                friction_deg,
                sigma3,
            } => {
                let k = crate::strength::k_of_friction(*friction_deg);
                let sc = 2.0 * cohesion * k.sqrt();
                sigma3
                    .iter()
                    .map(|&s3| EnvelopePoint {
                        s3,
                        s2: s3,
                        s1: sc + k * s3,
                    })
                    .collect()
            }
        };
        if pts.is_empty() {
            return Err("the envelope has no points".into());
        }
        for (k, p) in pts.iter().enumerate() {
            let ok = p.s1.is_finite()
                && p.s2.is_finite()
                && p.s3.is_finite()
                && p.s3 >= 0.0
                && p.s1 > p.s2.max(p.s3);
            if !ok {
                return Err(format!(
                    "point {k}: needs σ3 ≥ 0 and σ1 > σ2, σ3 (Pa, compression positive), got \
                     (σ3, σ2, σ1) = ({:e}, {:e}, {:e})",
                    p.s3, p.s2, p.s1
                ));
            }
        }
        Ok(pts)
    }
}

/// The confirmation of a calibration: after the search, every test runs once more at the best
/// parameters with these `--set` overrides after its own (`specimen.count=10000`: calibrate
/// on a small sample, confirm at full size), and each target's value there is reported
/// (`confirm.md`, `confirm.csv`). It does not decide whether the calibration is met.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Confirm {
    /// The overrides of the confirmation runs (one or more).
    pub sets: Vec<String>,
}

/// Output settings of a calibration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationOutput {
    /// The calibration folder (default `runs/<name>`); relative to the working directory.
    #[serde(default)]
    pub dir: Option<String>,
}

fn default_jobs() -> usize {
    2
}

fn default_fd_step() -> f64 {
    0.15
}

/// A calibration file (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Short name: the default folder `runs/<name>`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The test kinds (one or more).
    pub tests: Vec<CalibrationTest>,
    /// The targets (one or more).
    pub targets: Vec<Target>,
    /// The parameters (one or more).
    pub parameters: Vec<Parameter>,
    /// Most simulations (each evaluation runs every test once).
    pub budget: usize,
    /// Simulations at a time (default 2).
    #[serde(default = "default_jobs")]
    pub jobs: usize,
    /// Finite-difference step of the sensitivities, in ln(parameter) (default 0.15: +16%).
    #[serde(default = "default_fd_step")]
    pub fd_step: f64,
    /// A strength envelope as targets ([`Envelope`]): its points become tests `p0`, `p1`, ...
    #[serde(default)]
    pub envelope: Option<Envelope>,
    /// A confirmation of the best point at another size ([`Confirm`]).
    #[serde(default)]
    pub confirm: Option<Confirm>,
    /// Where the calibration writes.
    #[serde(default)]
    pub output: CalibrationOutput,
}

impl Calibration {
    /// Checks the file itself: plain names, unique tests and parameters, targets naming a
    /// test, positive tolerances and weights, bounds 0 < min ≤ start ≤ max, a budget of at
    /// least one evaluation. The scenes are checked by the caller, which can build them.
    pub fn validate(&self, v: &mut Validator) {
        v.check("name", validate::plain_name(&self.name), || {
            format!(
                "must be a single folder name (no `/`, `\\`, `.` or `..`), got {:?}",
                self.name
            )
        });
        let env = self.envelope.is_some();
        v.check("tests", env || !self.tests.is_empty(), || {
            "a calibration needs one or more tests (or an envelope)".into()
        });
        for (k, t) in self.tests.iter().enumerate() {
            let f = format!("tests[{k}]");
            v.check(&format!("{f}.name"), validate::plain_name(&t.name), || {
                format!("must be a single folder name, got {:?}", t.name)
            });
            let dup = self.tests[..k].iter().any(|o| o.name == t.name);
            v.check(&format!("{f}.name"), !dup, || {
                format!("test {:?} is given twice", t.name)
            });
            v.check(&format!("{f}.scene"), !t.scene.trim().is_empty(), || {
                "must name the test's scene file".into()
            });
            validate::check_sets(v, &format!("{f}.sets"), &t.sets);
        }
        v.check("targets", env || !self.targets.is_empty(), || {
            "a calibration needs one or more targets (or an envelope)".into()
        });
        if let Some(e) = &self.envelope {
            v.check("envelope.scene", !e.scene.trim().is_empty(), || {
                "must name the envelope's scene file".into()
            });
            validate::check_sets(v, "envelope.sets", &e.sets);
            v.check(
                "envelope.rms",
                e.rms.is_finite() && e.rms > 0.0 && e.rms < 1.0,
                || format!("must be in (0, 1) (a relative RMS error), got {}", e.rms),
            );
            v.positive("envelope.weight", e.weight);
            for (k, i) in e.fit.iter().enumerate() {
                v.check(
                    &format!("envelope.fit[{k}]"),
                    !e.fit[..k].contains(i),
                    || format!("point {i} is listed twice"),
                );
            }
            match &e.points {
                EnvelopePoints::Csv(f) => {
                    v.check("envelope.points", !f.trim().is_empty(), || {
                        "must name the CSV file".into()
                    });
                }
                EnvelopePoints::Points(p) => {
                    v.check("envelope.points", !p.is_empty(), || {
                        "needs one or more (σ3, σ2, σ1) points".into()
                    });
                }
                EnvelopePoints::HoekBrown {
                    sigma_c,
                    m,
                    s,
                    sigma3,
                } => {
                    v.positive("envelope.points.HoekBrown.sigma_c", *sigma_c);
                    v.positive("envelope.points.HoekBrown.m", *m);
                    v.positive("envelope.points.HoekBrown.s", *s);
                    v.check(
                        "envelope.points.HoekBrown.sigma3",
                        !sigma3.is_empty(),
                        || "needs one or more confinements".into(),
                    );
                }
                EnvelopePoints::MohrCoulomb {
                    cohesion,
                    friction_deg,
                    sigma3,
                } => {
                    v.positive("envelope.points.MohrCoulomb.cohesion", *cohesion);
                    v.in_range(
                        "envelope.points.MohrCoulomb.friction_deg",
                        *friction_deg,
                        0.0,
                        89.0,
                    );
                    v.check(
                        "envelope.points.MohrCoulomb.sigma3",
                        !sigma3.is_empty(),
                        || "needs one or more confinements".into(),
                    );
                }
            }
        }
        for (k, t) in self.targets.iter().enumerate() {
            let f = format!("targets[{k}]");
            let names: Vec<&str> = self.tests.iter().map(|x| x.name.as_str()).collect();
            v.check(
                &format!("{f}.test"),
                names.contains(&t.test.as_str()),
                || {
                    format!(
                        "names no test (tests: {}), got {:?}",
                        names.join(", "),
                        t.test
                    )
                },
            );
            let dup = self.targets[..k]
                .iter()
                .any(|o| o.test == t.test && o.quantity == t.quantity);
            v.check(&f, !dup, || {
                format!("{:?} of test {:?} is targeted twice", t.quantity, t.test)
            });
            match t.quantity {
                Quantity::Poisson => v.check(
                    &format!("{f}.value"),
                    t.value.is_finite() && t.value > -1.0 && t.value < 0.5,
                    || format!("Poisson's ratio must be in (−1, 0.5), got {}", t.value),
                ),
                _ => v.positive(&format!("{f}.value"), t.value),
            }
            v.positive(&format!("{f}.tolerance"), t.tolerance.value());
            v.positive(&format!("{f}.weight"), t.weight);
        }
        if let Some(c) = &self.confirm {
            v.check("confirm.sets", !c.sets.is_empty(), || {
                "a confirmation needs one or more overrides (`specimen.count=10000`)".into()
            });
            validate::check_sets(v, "confirm.sets", &c.sets);
        }
        v.check("parameters", !self.parameters.is_empty(), || {
            "a calibration needs one or more parameters".into()
        });
        for (k, p) in self.parameters.iter().enumerate() {
            let f = format!("parameters[{k}]");
            let path = p.path.trim();
            v.check(
                &format!("{f}.path"),
                !path.is_empty() && !path.contains('=') && !path.ends_with('.'),
                || format!("must be a dotted field path without `=`, got {:?}", p.path),
            );
            let dup = self.parameters[..k].iter().any(|o| o.path.trim() == path);
            v.check(&format!("{f}.path"), !dup, || {
                format!("parameter {path:?} is given twice")
            });
            for (i, t) in p.ties.iter().enumerate() {
                let tp = t.path.trim();
                v.check(
                    &format!("{f}.ties[{i}].path"),
                    !tp.is_empty() && !tp.contains('=') && tp != path,
                    || {
                        format!(
                            "must be a dotted field path other than the parameter's, got {:?}",
                            t.path
                        )
                    },
                );
                v.positive(&format!("{f}.ties[{i}].ratio"), t.ratio);
            }
            if let Some(t) = &p.template {
                v.check(
                    &format!("{f}.template"),
                    t.matches("{}").count() == 1,
                    || format!("must hold `{{}}` once, where the number goes, got {t:?}"),
                );
            }
            v.positive(&format!("{f}.min"), p.min);
            v.check(
                &format!("{f}.max"),
                p.max.is_finite() && p.max >= p.min,
                || format!("must be finite and >= min ({}), got {}", p.min, p.max),
            );
            v.check(
                &format!("{f}.start"),
                p.start.is_finite() && p.start >= p.min && p.start <= p.max,
                || {
                    format!(
                        "must lie in [min, max] = [{}, {}], got {}",
                        p.min, p.max, p.start
                    )
                },
            );
        }
        let per_eval = self.tests.len() + self.envelope.as_ref().map_or(0, |e| e.fit.len().max(1));
        v.check("budget", self.budget >= per_eval.max(1), || {
            format!(
                "must allow one evaluation ({per_eval} simulations: one per test), got {}",
                self.budget
            )
        });
        v.check("jobs", self.jobs >= 1, || {
            format!("must be >= 1, got {}", self.jobs)
        });
        v.check(
            "fd_step",
            self.fd_step.is_finite() && self.fd_step > 0.0 && self.fd_step <= 1.0,
            || {
                format!(
                    "must be in (0, 1] (a step in ln(parameter)), got {}",
                    self.fd_step
                )
            },
        );
    }

    /// Each parameter's name in tables and folder names: the last component of its path, or
    /// the last two (`criterion.m`, `heterogeneity.m`) where another parameter shares the
    /// last.
    pub fn labels(&self) -> Vec<String> {
        self.parameters
            .iter()
            .map(|p| {
                let shared = self
                    .parameters
                    .iter()
                    .filter(|o| o.short() == p.short())
                    .count()
                    > 1;
                if shared {
                    let parts: Vec<&str> = p.path.trim().rsplit('.').take(2).collect();
                    parts.into_iter().rev().collect::<Vec<_>>().join(".")
                } else {
                    p.short().to_string()
                }
            })
            .collect()
    }

    /// The calibration folder (the `--out` override wins).
    pub fn output_dir(&self, out: Option<&Path>) -> PathBuf {
        match (out, &self.output.dir) {
            (Some(o), _) => o.to_path_buf(),
            (None, Some(d)) => PathBuf::from(d),
            (None, None) => PathBuf::from("runs").join(&self.name),
        }
    }
}

/// A calibration file with the file it came from.
#[derive(Debug, Clone)]
pub struct LoadedCalibration {
    /// The parsed and validated calibration.
    pub calibration: Calibration,
    /// The calibration file.
    pub path: PathBuf,
    /// Its text (to locate errors found later at their fields).
    pub text: String,
    /// Each test's scene file, resolved against the calibration file's folder.
    pub scenes: Vec<PathBuf>,
    /// The envelope's points (Pa; empty without an envelope).
    pub envelope_points: Vec<EnvelopePoint>,
    /// The envelope's scene file, resolved against the calibration file's folder.
    pub envelope_scene: Option<PathBuf>,
}

impl LoadedCalibration {
    /// An error at a field of the calibration file, located in its text.
    pub fn error(&self, field: &str, message: impl Into<String>) -> SceneError {
        validate::located(&self.path, &self.text, field, message.into())
    }
}

/// Parses and validates calibration text; `file` names it in errors.
pub fn parse_calibration(text: &str, file: &str) -> Result<Calibration, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let c: Calibration = validate::deserialize_as(text, file)?;
    let mut v = Validator::default();
    c.validate(&mut v);
    validate::first_error(v, text, file, validate::locate_indexed)?;
    Ok(c)
}

/// Reads and validates a calibration file and resolves its scenes against the file's folder.
pub fn load_calibration(path: &Path) -> Result<LoadedCalibration, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::unlocated(
            file.clone(),
            String::new(),
            format!("cannot read the calibration file: {e}"),
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text).to_string();
    let calibration = parse_calibration(&text, &file)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let scenes = calibration
        .tests
        .iter()
        .map(|t| dir.join(t.scene.trim()))
        .collect();
    let envelope_scene = calibration
        .envelope
        .as_ref()
        .map(|e| dir.join(e.scene.trim()));
    let mut loaded = LoadedCalibration {
        calibration,
        path: path.to_path_buf(),
        text,
        scenes,
        envelope_points: Vec::new(),
        envelope_scene,
    };
    if let Some(e) = &loaded.calibration.envelope {
        let pts = e
            .points
            .resolve(dir)
            .map_err(|m| loaded.error("envelope.points", m))?;
        for (k, i) in e.fit.iter().enumerate() {
            if *i >= pts.len() {
                return Err(loaded.error(
                    &format!("envelope.fit[{k}]"),
                    format!(
                        "names no point (there are {}: 0 to {}), got {i}",
                        pts.len(),
                        pts.len() - 1
                    ),
                ));
            }
        }
        let n = loaded.calibration.tests.len()
            + if e.fit.is_empty() {
                pts.len()
            } else {
                e.fit.len()
            };
        if loaded.calibration.budget < n {
            return Err(loaded.error(
                "budget",
                format!(
                    "must allow one evaluation ({n} simulations: one per test and fitted \
                     envelope point), got {}",
                    loaded.calibration.budget
                ),
            ));
        }
        if let Some(s) = &loaded.envelope_scene {
            if !s.is_file() {
                let got = e.scene.clone();
                return Err(loaded.error(
                    "envelope.scene",
                    format!(
                        "no such file {} (the scene is relative to the calibration file), got {got:?}",
                        s.display()
                    ),
                ));
            }
        }
        loaded.envelope_points = pts;
    }
    for (k, s) in loaded.scenes.iter().enumerate() {
        if !s.is_file() {
            return Err(loaded.error(
                &format!("tests[{k}].scene"),
                format!(
                    "no such file {} (the scene is relative to the calibration file), got {:?}",
                    s.display(),
                    loaded.calibration.tests[k].scene
                ),
            ));
        }
    }
    Ok(loaded)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"Calibration(
    name: "c",
    tests: [Test(name: "ucs", scene: "s.ron")],
    targets: [
        Target(test: "ucs", quantity: Young, value: 11e9, tolerance: Relative(0.05)),
        Target(test: "ucs", quantity: Poisson, value: 0.18, tolerance: Absolute(0.03)),
    ],
    parameters: [
        Parameter(path: "method.young", start: 16e9, min: 1e9, max: 100e9, law: Stiffness),
    ],
    budget: 10,
)"#;

    #[test]
    fn a_good_file_parses_with_defaults() {
        let c = parse_calibration(GOOD, "c.ron").unwrap();
        assert_eq!(c.jobs, 2);
        assert_eq!(c.fd_step, 0.15);
        assert_eq!(c.targets[0].weight, 1.0);
        assert_eq!(c.parameters[0].short(), "young");
        assert_eq!(c.labels(), ["young"]);
        let mut two = c.clone();
        two.parameters[0].path = "method.criterion.m".into();
        two.parameters.push(two.parameters[0].clone());
        two.parameters[1].path = "method.heterogeneity.m".into();
        assert_eq!(two.labels(), ["criterion.m", "heterogeneity.m"]);
        assert_eq!(c.parameters[0].set(1.6e10), "method.young=1.6e10");
        let mut p = c.parameters[0].clone();
        p.template = Some("Coordination({})".into());
        assert_eq!(p.set(13.0), "method.young=Coordination(1.3e1)");
        assert_eq!(c.output_dir(None), PathBuf::from("runs/c"));
    }

    /// Each bad value is refused at its field, on its line, with the value in the message.
    #[test]
    fn bad_values_are_located() {
        let cases = [
            (
                "test: \"ucs\", quantity: Young",
                "test: \"uc\", quantity: Young",
                "targets[0].test",
                5,
                "\"uc\"",
            ),
            (
                "start: 16e9",
                "start: 200e9",
                "parameters[0].start",
                9,
                "200000000000",
            ),
            (
                "min: 1e9",
                "min: -1e9",
                "parameters[0].min",
                9,
                "-1000000000",
            ),
            ("value: 0.18", "value: 0.7", "targets[1].value", 6, "0.7"),
            (
                "Absolute(0.03)",
                "Absolute(0)",
                "targets[1].tolerance",
                6,
                "got 0",
            ),
            ("budget: 10", "budget: 0", "budget", 11, "got 0"),
        ];
        for (from, to, field, line, bad) in cases {
            let text = GOOD.replace(from, to);
            let e = parse_calibration(&text, "c.ron").unwrap_err();
            assert_eq!(e.field, field, "{to}: {e}");
            assert_eq!(e.line, line, "{to}: {e}");
            assert!(e.message.contains(bad), "{to}: {e}");
            assert_eq!(e.file, "c.ron");
        }
        // An unknown field is refused by the parser, at its line.
        let e = parse_calibration(&GOOD.replace("budget: 10", "budgett: 10"), "c.ron").unwrap_err();
        assert_eq!(e.line, 11, "{e}");
    }

    const ENVELOPE: &str = r#"Calibration(
    name: "e",
    tests: [],
    targets: [],
    envelope: Some((
        scene: "s.ron",
        points: HoekBrown(sigma_c: 100e6, m: 10.0, sigma3: [0.0, 10e6]),
        rms: 0.1,
    )),
    parameters: [
        Parameter(path: "method.criterion.sigma_c", start: 1e8, min: 1e7, max: 1e9, law: Criterion),
    ],
    budget: 4,
)"#;

    /// An envelope alone is a calibration; its Hoek–Brown and Mohr–Coulomb points are the
    /// envelopes' σ1; a bad RMS or a repeated fit index is refused at its field.
    #[test]
    fn envelopes_parse_resolve_and_are_checked() {
        let c = parse_calibration(ENVELOPE, "e.ron").unwrap();
        let e = c.envelope.as_ref().unwrap();
        assert_eq!(e.weight, 1.0);
        let p = e.points.resolve(Path::new(".")).unwrap();
        assert_eq!(p.len(), 2);
        assert!((p[0].s1 - 100e6).abs() < 1.0, "{p:?}");
        // σ1 = σ3 + √(m σc σ3 + σc²) = 10 + √(10·100·10 + 100²) = 10 + 141.42 MPa.
        assert!((p[1].s1 - 151.421e6).abs() < 1e4, "{p:?}");
        assert_eq!(p[1].s2, p[1].s3);
        let mc = EnvelopePoints::MohrCoulomb {
            cohesion: 10e6,
            friction_deg: 30.0,
            sigma3: vec![10e6],
        };
        // k = 3, σc = 2c√k = 34.64 MPa: σ1 = 34.64 + 30 MPa.
        let p = mc.resolve(Path::new(".")).unwrap();
        assert!((p[0].s1 - 64.641e6).abs() < 1e4, "{p:?}");
        let e = parse_calibration(&ENVELOPE.replace("rms: 0.1", "rms: 1.5"), "e.ron").unwrap_err();
        assert_eq!(e.field, "envelope.rms", "{e}");
        assert_eq!(e.line, 8, "{e}");
        assert!(e.message.contains("1.5"), "{e}");
        let e = parse_calibration(
            &ENVELOPE.replace("rms: 0.1,", "rms: 0.1, fit: [1, 1],"),
            "e.ron",
        )
        .unwrap_err();
        assert_eq!(e.field, "envelope.fit[1]", "{e}");
        let bad = EnvelopePoints::Points(vec![(10e6, 5e6, 8e6)]);
        assert!(bad.resolve(Path::new(".")).unwrap_err().contains("point 0"));
    }
}
