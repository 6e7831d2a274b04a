//! Scene parameters of the loading (test type and boundary control). Stresses are
//! compression positive (Pa), rates are per platen (m/s) or total strain rates (1/s).

use super::Validator;
use serde::{Deserialize, Serialize};

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    /// x (index 0).
    X,
    /// y (index 1).
    Y,
    /// z (index 2).
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// Loading rate of a strain-controlled axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Rate {
    /// Each platen moves at this speed (m/s) towards (compression) or away from (tension)
    /// the specimen; seed 001 used 0.025 m/s.
    Velocity(f64),
    /// Total engineering strain rate of the axis (1/s), split between the two platens.
    StrainRate(f64),
}

/// Servo control of a stress-controlled wall pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// Gain as a fraction of the stability bound (0 < gain ≤ 1).
    #[serde(default = "default_gain")]
    pub gain: f64,
    /// Relative stress error under which the target counts as reached.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// Largest wall speed the servo may command (m/s); None: no cap beyond the gain bound.
    #[serde(default)]
    pub max_velocity: Option<f64>,
    /// Consecutive control steps with every servo stress within `tolerance` before a stress
    /// path stage counts as complete (consolidation → σ2 raise → axial loading).
    #[serde(default = "default_settle")]
    pub settle_steps: u64,
    /// Time (s) over which the servo target of each stress-path stage (consolidation, σ2
    /// raise, hydrostatic) ramps smoothly from the stress at the stage start to its final
    /// value, with the (1 − cos) profile of the axial rate; 0 (default) aims at the final
    /// value from the first step. A step target makes the first wall moves fast (the
    /// deadbeat speed assumes a quasi-static response), and at tens of MPa the resulting
    /// impact can crack the specimen's surface layers during consolidation.
    #[serde(default)]
    pub ramp_time: f64,
    /// Steps a stress-path stage (consolidation, σ2 raise) of a triaxial or true-triaxial
    /// test may take before the run stops with `StageNotReached`: a specimen that fails on
    /// the stress path never settles, and its servo would otherwise chase the target until
    /// `stop.max_steps`.
    #[serde(default = "default_max_stage_steps")]
    pub max_stage_steps: u64,
}

fn default_gain() -> f64 {
    0.3
}
fn default_tol() -> f64 {
    0.01
}
fn default_settle() -> u64 {
    100
}
fn default_max_stage_steps() -> u64 {
    50_000
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            gain: default_gain(),
            tolerance: default_tol(),
            max_velocity: None,
            settle_steps: default_settle(),
            ramp_time: 0.0,
            max_stage_steps: default_max_stage_steps(),
        }
    }
}

fn default_axis() -> Axis {
    Axis::Y
}

/// The test type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LoadingConfig {
    /// Uniaxial compression between two rigid platens normal to `axis`.
    Uniaxial {
        /// Loading axis (σ1).
        #[serde(default = "default_axis")]
        axis: Axis,
        /// Platen rate.
        rate: Rate,
        /// Time over which the rate ramps smoothly from rest (s).
        #[serde(default)]
        ramp_time: f64,
        /// Coulomb friction of the platens.
        #[serde(default)]
        platen_friction: f64,
    },
    /// Conventional triaxial: lateral walls servo-controlled to σ2 = σ3 = `confining`, then
    /// axial loading at constant rate.
    Triaxial {
        /// Loading axis (σ1).
        #[serde(default = "default_axis")]
        axis: Axis,
        /// Platen rate.
        rate: Rate,
        /// Confining stress σ3 (Pa, compression positive).
        confining: f64,
        /// Ramp time of the axial rate (s).
        #[serde(default)]
        ramp_time: f64,
        /// Servo settings.
        #[serde(default)]
        servo: ServoConfig,
        /// Coulomb friction of the two axial platens (the lateral walls stay frictionless).
        #[serde(default)]
        platen_friction: f64,
    },
    /// True triaxial: hydrostatic to σ3, then σ2 to its target, then axial loading with σ2 and
    /// σ3 servo-controlled independently.
    TrueTriaxial {
        /// Axis of σ1.
        #[serde(default = "default_axis")]
        axis1: Axis,
        /// Axis of σ2.
        axis2: Axis,
        /// σ2 (Pa).
        sigma2: f64,
        /// σ3 (Pa).
        sigma3: f64,
        /// Platen rate of σ1.
        rate: Rate,
        /// Ramp time of the axial rate (s).
        #[serde(default)]
        ramp_time: f64,
        /// Servo settings.
        #[serde(default)]
        servo: ServoConfig,
        /// Coulomb friction of the two σ1 platens (the other walls stay frictionless).
        #[serde(default)]
        platen_friction: f64,
    },
    /// Direct tension: end layers of thickness `grip` gripped and pulled apart.
    DirectTension {
        /// Pulling axis.
        #[serde(default = "default_axis")]
        axis: Axis,
        /// Grip speed (each end).
        rate: Rate,
        /// Thickness of each gripped end layer (m).
        grip: f64,
        /// Ramp time (s).
        #[serde(default)]
        ramp_time: f64,
    },
    /// Brazilian disc: two platens normal to `axis` on a cylinder whose axis is `disc_axis`.
    Brazilian {
        /// Loading axis.
        axis: Axis,
        /// Platen rate.
        rate: Rate,
        /// Ramp time (s).
        #[serde(default)]
        ramp_time: f64,
        /// Axis of the disc (cylinder axis, normal to the loading axis); None: inferred from
        /// the particles (the axis whose cross-section is a circle).
        #[serde(default)]
        disc_axis: Option<Axis>,
        /// Coulomb friction of the platens.
        #[serde(default)]
        platen_friction: f64,
    },
    /// Hydrostatic compression by six servo walls to `pressure`.
    Hydrostatic {
        /// Target pressure (Pa).
        pressure: f64,
        /// Servo settings.
        #[serde(default)]
        servo: ServoConfig,
    },
    /// No walls (free specimen), for verification runs.
    Free,
}

impl LoadingConfig {
    /// Checks the values; `p` is the field path prefix.
    pub fn validate(&self, v: &mut Validator, p: &str) {
        let rate = |v: &mut Validator, r: &Rate, variant: &str| {
            let x = match r {
                Rate::Velocity(x) | Rate::StrainRate(x) => *x,
            };
            v.positive(&format!("{p}.{variant}.rate"), x);
        };
        let servo = |v: &mut Validator, s: &ServoConfig, variant: &str| {
            v.check(
                &format!("{p}.{variant}.servo.gain"),
                s.gain > 0.0 && s.gain <= 1.0,
                || format!("must be in (0, 1], got {}", s.gain),
            );
            v.check(
                &format!("{p}.{variant}.servo.tolerance"),
                s.tolerance > 0.0 && s.tolerance < 1.0,
                || format!("must be in (0, 1), got {}", s.tolerance),
            );
            if let Some(m) = s.max_velocity {
                v.positive(&format!("{p}.{variant}.servo.max_velocity"), m);
            }
            v.check(
                &format!("{p}.{variant}.servo.settle_steps"),
                s.settle_steps >= 1,
                || format!("must be >= 1, got {}", s.settle_steps),
            );
            v.check(
                &format!("{p}.{variant}.servo.max_stage_steps"),
                s.max_stage_steps > s.settle_steps,
                || {
                    format!(
                        "must exceed settle_steps ({}), got {}",
                        s.settle_steps, s.max_stage_steps
                    )
                },
            );
            v.check(
                &format!("{p}.{variant}.servo.ramp_time"),
                s.ramp_time.is_finite() && s.ramp_time >= 0.0,
                || format!("must be finite and >= 0, got {}", s.ramp_time),
            );
        };
        match self {
            LoadingConfig::Uniaxial {
                rate: r,
                ramp_time,
                platen_friction,
                ..
            } => {
                rate(v, r, "Uniaxial");
                v.non_negative(&format!("{p}.Uniaxial.ramp_time"), *ramp_time);
                v.non_negative(&format!("{p}.Uniaxial.platen_friction"), *platen_friction);
            }
            LoadingConfig::Triaxial {
                rate: r,
                confining,
                ramp_time,
                servo: s,
                platen_friction,
                ..
            } => {
                rate(v, r, "Triaxial");
                v.positive(&format!("{p}.Triaxial.confining"), *confining);
                v.non_negative(&format!("{p}.Triaxial.ramp_time"), *ramp_time);
                v.non_negative(&format!("{p}.Triaxial.platen_friction"), *platen_friction);
                servo(v, s, "Triaxial");
            }
            LoadingConfig::TrueTriaxial {
                axis1,
                axis2,
                sigma2,
                sigma3,
                rate: r,
                ramp_time,
                servo: s,
                platen_friction,
            } => {
                rate(v, r, "TrueTriaxial");
                v.non_negative(
                    &format!("{p}.TrueTriaxial.platen_friction"),
                    *platen_friction,
                );
                v.check(&format!("{p}.TrueTriaxial.axis2"), axis1 != axis2, || {
                    format!("must differ from axis1, both are {axis2:?}")
                });
                v.positive(&format!("{p}.TrueTriaxial.sigma3"), *sigma3);
                v.check(
                    &format!("{p}.TrueTriaxial.sigma2"),
                    sigma2.is_finite() && sigma2 >= sigma3,
                    || format!("must be >= sigma3 ({sigma3}), got {sigma2}"),
                );
                v.non_negative(&format!("{p}.TrueTriaxial.ramp_time"), *ramp_time);
                servo(v, s, "TrueTriaxial");
            }
            LoadingConfig::DirectTension {
                rate: r,
                grip,
                ramp_time,
                ..
            } => {
                rate(v, r, "DirectTension");
                v.positive(&format!("{p}.DirectTension.grip"), *grip);
                v.non_negative(&format!("{p}.DirectTension.ramp_time"), *ramp_time);
            }
            LoadingConfig::Brazilian {
                axis,
                rate: r,
                ramp_time,
                disc_axis,
                platen_friction,
            } => {
                rate(v, r, "Brazilian");
                v.non_negative(&format!("{p}.Brazilian.ramp_time"), *ramp_time);
                v.non_negative(&format!("{p}.Brazilian.platen_friction"), *platen_friction);
                if let Some(d) = disc_axis {
                    v.check(&format!("{p}.Brazilian.disc_axis"), d != axis, || {
                        format!("must differ from the loading axis, both are {d:?}")
                    });
                }
            }
            LoadingConfig::Hydrostatic { pressure, servo: s } => {
                v.positive(&format!("{p}.Hydrostatic.pressure"), *pressure);
                servo(v, s, "Hydrostatic");
            }
            LoadingConfig::Free => {}
        }
    }

    /// The test type's name.
    pub fn name(&self) -> &'static str {
        match self {
            LoadingConfig::Uniaxial { .. } => "uniaxial",
            LoadingConfig::Triaxial { .. } => "triaxial",
            LoadingConfig::TrueTriaxial { .. } => "true-triaxial",
            LoadingConfig::DirectTension { .. } => "direct-tension",
            LoadingConfig::Brazilian { .. } => "brazilian",
            LoadingConfig::Hydrostatic { .. } => "hydrostatic",
            LoadingConfig::Free => "free",
        }
    }

    /// The variant's name as written in scenes (`Uniaxial`, ...).
    pub fn variant(&self) -> &'static str {
        match self {
            LoadingConfig::Uniaxial { .. } => "Uniaxial",
            LoadingConfig::Triaxial { .. } => "Triaxial",
            LoadingConfig::TrueTriaxial { .. } => "TrueTriaxial",
            LoadingConfig::DirectTension { .. } => "DirectTension",
            LoadingConfig::Brazilian { .. } => "Brazilian",
            LoadingConfig::Hydrostatic { .. } => "Hydrostatic",
            LoadingConfig::Free => "Free",
        }
    }
}

const AXIS_NAME: [&str; 3] = ["x", "y", "z"];

/// The two coordinate axes other than `a`, in increasing order.
fn other_axes(a: usize) -> [usize; 2] {
    match a {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

/// Checks that spheres (`centers`, `radii`, surface bounds `lo`..`hi`) form a disc with axis
/// `c`: a round cross-section normal to it (within 5%) and no sphere beyond 1.05 × the
/// disc radius from the axis (a box fills its corners).
pub fn disc_check(
    centers: &[crate::Vec3],
    radii: &[f64],
    lo: &crate::Vec3,
    hi: &crate::Vec3,
    c: usize,
) -> Result<(), String> {
    let [a, b] = other_axes(c);
    let (ea, eb) = (hi[a] - lo[a], hi[b] - lo[b]);
    if (ea - eb).abs() > 0.05 * ea.max(eb) {
        return Err(format!(
            "cross-section normal to {} is {ea} m × {eb} m, not round",
            AXIS_NAME[c]
        ));
    }
    let r_ext = 0.5 * ea.max(eb);
    let (ca, cb) = (0.5 * (lo[a] + hi[a]), 0.5 * (lo[b] + hi[b]));
    let mut worst = 0.0f64;
    for (x, r) in centers.iter().zip(radii) {
        let d = ((x[a] - ca).powi(2) + (x[b] - cb).powi(2)).sqrt() + r;
        worst = worst.max(d);
    }
    if worst > 1.05 * r_ext {
        return Err(format!(
            "particles reach {worst} m from the {} axis, beyond the disc radius {r_ext} m \
             (the corners of the box are filled)",
            AXIS_NAME[c]
        ));
    }
    Ok(())
}

/// The disc axis of a Brazilian test on `axis`: `given` if the spheres form a disc about it,
/// else the first of the two other axes (the thinner extent first, a disc being usually thin)
/// about which they do.
pub fn find_disc_axis(
    centers: &[crate::Vec3],
    radii: &[f64],
    lo: &crate::Vec3,
    hi: &crate::Vec3,
    axis: usize,
    given: Option<usize>,
) -> Result<usize, String> {
    if let Some(d) = given {
        return disc_check(centers, radii, lo, hi, d).map(|()| d);
    }
    let mut cand = other_axes(axis);
    let l0 = hi - lo;
    if l0[cand[1]] < l0[cand[0]] {
        cand.swap(0, 1);
    }
    let mut why = Vec::new();
    for k in cand {
        match disc_check(centers, radii, lo, hi, k) {
            Ok(()) => return Ok(k),
            Err(e) => why.push(e),
        }
    }
    Err(why.join("; "))
}
