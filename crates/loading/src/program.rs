//! The loading program: the kind of test, its stages and the control mode of each axis in
//! each stage, and the smooth ramp from rest shared by the axial rate and the servo targets.
//! Every question that depends on the kind of test is a method of [`Kind`]; the controller
//! asks them instead of matching the kind.

use crate::Controller;
use std::f64::consts::PI;

/// Stage of the loading program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Stage {
    /// Hydrostatic consolidation (all servo axes to the same stress); Hydrostatic tests stay here.
    Consolidation,
    /// True triaxial: σ2 (and σ1) raised to σ2 while σ3 is held.
    RaiseSigma2,
    /// Axial loading at the prescribed rate (phase 1).
    Axial,
    /// Free specimen, nothing is controlled.
    Free,
}

/// Control mode of one coordinate axis in the current stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mode {
    /// No walls on this axis.
    None,
    /// Walls at the ramped rate.
    Rate,
    /// Walls servo-controlled to this compressive stress (Pa).
    Servo(f64),
}

/// The kind of test and its parameters: what the controller dispatches on, through the
/// questions of its methods.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) enum Kind {
    /// Uniaxial compression: one axis at the rate, free lateral surfaces.
    Uniaxial,
    /// Conventional triaxial: consolidation to the confining stress, then axial loading.
    Triaxial { confining: f64 },
    /// True triaxial: hydrostatic to σ3, σ2 raised, then axial loading.
    TrueTriaxial { sigma2: f64, sigma3: f64 },
    /// Direct tension: gripped end layers of thickness `grip` (m) pulled apart.
    DirectTension { grip: f64 },
    /// Brazilian disc between two platens, disc axis `disc_axis`.
    Brazilian { disc_axis: usize },
    /// Six servo walls to one pressure.
    Hydrostatic { pressure: f64 },
    /// No walls, no grips.
    Free,
}

impl Kind {
    /// Whether the test has servo-controlled walls (triaxial, true triaxial, hydrostatic).
    pub(crate) fn uses_servo(&self) -> bool {
        matches!(
            self,
            Kind::Triaxial { .. } | Kind::TrueTriaxial { .. } | Kind::Hydrostatic { .. }
        )
    }

    /// The stage the program starts in: consolidation for the servo tests, `Free` for a free
    /// specimen, axial loading from the start for the others.
    pub(crate) fn first_stage(&self) -> Stage {
        if self.uses_servo() {
            Stage::Consolidation
        } else if matches!(self, Kind::Free) {
            Stage::Free
        } else {
            Stage::Axial
        }
    }

    /// The stage that follows `stage` once its servo targets have settled; `None` where the
    /// program stays (axial loading, hydrostatic consolidation, tests without a stress path).
    pub(crate) fn next_stage(&self, stage: Stage) -> Option<Stage> {
        match (self, stage) {
            (Kind::Triaxial { .. }, Stage::Consolidation) => Some(Stage::Axial),
            (Kind::TrueTriaxial { .. }, Stage::Consolidation) => Some(Stage::RaiseSigma2),
            (Kind::TrueTriaxial { .. }, Stage::RaiseSigma2) => Some(Stage::Axial),
            _ => None,
        }
    }

    /// Whether a stress path (consolidation, σ2 raise) leads to axial loading: triaxial and
    /// true triaxial.
    pub(crate) fn has_stress_path(&self) -> bool {
        matches!(self, Kind::Triaxial { .. } | Kind::TrueTriaxial { .. })
    }

    /// Whether the test ever loads axially (phase 1): all but hydrostatic and free tests.
    pub(crate) fn has_axial_phase(&self) -> bool {
        !matches!(self, Kind::Hydrostatic { .. } | Kind::Free)
    }

    /// Thickness of the gripped end layers (m) when the test pulls on grips (direct tension);
    /// `None` for tests loaded by walls.
    pub(crate) fn grip(&self) -> Option<f64> {
        match *self {
            Kind::DirectTension { grip } => Some(grip),
            _ => None,
        }
    }

    /// Whether the loading axis is driven and measured through gripped end layers instead of
    /// walls.
    pub(crate) fn grips_ends(&self) -> bool {
        self.grip().is_some()
    }

    /// Sign of loading along σ1: +1 for compression tests, −1 for direct tension.
    pub(crate) fn loading_sense(&self) -> f64 {
        match self {
            Kind::DirectTension { .. } => -1.0,
            _ => 1.0,
        }
    }

    /// The disc axis of a Brazilian test; `None` for other tests.
    pub(crate) fn disc_axis(&self) -> Option<usize> {
        match *self {
            Kind::Brazilian { disc_axis } => Some(disc_axis),
            _ => None,
        }
    }

    /// Control mode of coordinate axis `k` in `stage`, `axes` the coordinate axes of σ1, σ2, σ3.
    pub(crate) fn mode(&self, stage: Stage, axes: [usize; 3], k: usize) -> Mode {
        let a1 = axes[0];
        match (self, stage) {
            (Kind::Free, _) | (Kind::DirectTension { .. }, _) => Mode::None,
            (Kind::Uniaxial, _) | (Kind::Brazilian { .. }, _) => {
                if k == a1 {
                    Mode::Rate
                } else {
                    Mode::None
                }
            }
            (Kind::Hydrostatic { pressure }, _) => Mode::Servo(*pressure),
            (Kind::Triaxial { confining }, st) => {
                if k == a1 && st == Stage::Axial {
                    Mode::Rate
                } else {
                    Mode::Servo(*confining)
                }
            }
            (Kind::TrueTriaxial { sigma2, sigma3 }, st) => match st {
                Stage::Consolidation => Mode::Servo(*sigma3),
                Stage::RaiseSigma2 => {
                    if k == axes[2] {
                        Mode::Servo(*sigma3)
                    } else {
                        Mode::Servo(*sigma2)
                    }
                }
                _ => {
                    if k == a1 {
                        Mode::Rate
                    } else if k == axes[1] {
                        Mode::Servo(*sigma2)
                    } else {
                        Mode::Servo(*sigma3)
                    }
                }
            },
        }
    }
}

/// Smooth ramp factor in [0, 1]: (1 − cos(π·τ))/2, τ = t/ramp clipped; 1 when `ramp` = 0.
pub fn ramp_factor(t: f64, ramp: f64) -> f64 {
    if ramp <= 0.0 {
        return if t >= 0.0 { 1.0 } else { 0.0 };
    }
    let tau = (t / ramp).clamp(0.0, 1.0);
    0.5 * (1.0 - (PI * tau).cos())
}

impl Controller {
    /// Whether the test has servo-controlled walls.
    pub(crate) fn uses_servo(&self) -> bool {
        self.kind.uses_servo()
    }

    /// Control mode of coordinate axis `k` in the current stage.
    pub(crate) fn mode(&self, k: usize) -> Mode {
        self.kind.mode(self.stage, self.axes, k)
    }

    /// 0 while consolidating / following the stress path (and always for Hydrostatic and Free
    /// tests), 1 once axial loading runs (the stop rule and the post-peak detection only look
    /// at phase 1).
    pub fn phase(&self) -> u8 {
        if self.kind.has_axial_phase() && self.stage == Stage::Axial {
            1
        } else {
            0
        }
    }

    /// The current stage of the loading program.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// True when every servo axis has been within tolerance of its target for
    /// `servo.settle_steps` consecutive control steps in the current stage (Hydrostatic: the
    /// pressure is reached).
    pub fn settled(&self) -> bool {
        self.uses_servo() && self.settle_count >= self.servo.settle_steps
    }

    /// True when a stress-path stage that leads to axial loading (consolidation or σ2 raise of
    /// a triaxial or true-triaxial test) has run `servo.max_stage_steps` control steps
    /// without settling: the specimen cannot hold the requested stresses (it failed on the
    /// stress path, e.g. σ1 = σ2 above its biaxial strength during the σ2 raise).
    pub fn stalled(&self) -> bool {
        self.kind.has_stress_path()
            && self.stage != Stage::Axial
            && self.stage_steps >= self.servo.max_stage_steps
    }

    /// +1 for compression tests, −1 for direct tension: the sign that turns the row's σ1 and ε1
    /// into the values [`axial`](Self::axial) returns.
    pub fn loading_sense(&self) -> f64 {
        self.kind.loading_sense()
    }
}
