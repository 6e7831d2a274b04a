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
}

impl Quantity {
    /// Short name in tables (`E`, `nu`, `strength`).
    pub fn key(self) -> &'static str {
        match self {
            Quantity::Young => "E",
            Quantity::Poisson => "nu",
            Quantity::Strength => "strength",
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
        v.check("tests", !self.tests.is_empty(), || {
            "a calibration needs one or more tests".into()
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
        v.check("targets", !self.targets.is_empty(), || {
            "a calibration needs one or more targets".into()
        });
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
        v.check("budget", self.budget >= self.tests.len().max(1), || {
            format!(
                "must allow one evaluation ({} simulations: one per test), got {}",
                self.tests.len(),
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
    let loaded = LoadedCalibration {
        calibration,
        path: path.to_path_buf(),
        text,
        scenes,
    };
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
}
