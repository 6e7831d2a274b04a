//! Construction of a controller from the loading config: validation, the kind of test and
//! its axes, rates and servo settings, the walls on the faces of the specimen and, for direct
//! tension, the grip layers flagged on the particles.

use crate::controller::others;
use crate::program::{Kind, Mode, Stage};
use crate::Controller;
use saxum_core::particles::flags;
use saxum_core::scene::{find_disc_axis, Axis, LoadingConfig, Rate, ServoConfig, Validator};
use saxum_core::{Boundary, Grip, ParticleSet, Side, Vec3, Wall};
use thiserror::Error;

/// Why a loading could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LoadingError {
    /// A configuration value failed validation.
    #[error("invalid loading config: {field}: {message}")]
    Config {
        /// Field path (e.g. `loading.Triaxial.confining`).
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The specimen bounds are not a finite box of positive size.
    #[error("specimen bounds are degenerate: min {min:?}, max {max:?}")]
    BadBounds {
        /// Lower corner.
        min: [f64; 3],
        /// Upper corner.
        max: [f64; 3],
    },
    /// A servo-controlled test needs a positive modulus hint.
    #[error("modulus_hint must be a finite number > 0 for a servo-controlled test, got {0}")]
    BadModulus(f64),
    /// The grip layers would overlap.
    #[error(
        "grip thickness {grip} m is not less than half the specimen length {half} m along {axis:?}"
    )]
    GripTooThick {
        /// Grip thickness (m).
        grip: f64,
        /// Half the specimen length along the axis (m).
        half: f64,
        /// Pulling axis.
        axis: Axis,
    },
    /// No particle centre lies in a grip layer.
    #[error("no particles in the {side} grip layer (thickness {grip} m along {axis:?}, face at {face} m)")]
    EmptyGrip {
        /// "low" or "high".
        side: &'static str,
        /// Grip thickness (m).
        grip: f64,
        /// Pulling axis.
        axis: Axis,
        /// Coordinate of the end face (m).
        face: f64,
    },
    /// Brazilian test on a specimen that is not a disc.
    #[error("Brazilian test needs a cylindrical (disc) specimen: {0}")]
    NotCylinder(String),
}

fn axis_of(i: usize) -> Axis {
    match i {
        0 => Axis::X,
        1 => Axis::Y,
        _ => Axis::Z,
    }
}

/// Full platen (grip) speed of `rate` on a specimen (gauge) length `length` (m/s).
fn speed_of(rate: Rate, length: f64) -> f64 {
    match rate {
        Rate::Velocity(v) => v,
        Rate::StrainRate(r) => 0.5 * r * length,
    }
}

impl Controller {
    /// Builds the walls (and grips) around the specimen from the config. `bbox_min/max` are the
    /// specimen's particle-surface bounds; walls start on its faces. `particles` lets
    /// DirectTension flag the end layers with GRIP_LOW / GRIP_HIGH (particles whose centre lies
    /// within `grip` of each end face along the axis; other grip bits are cleared) and lets
    /// Brazilian check (or infer) the disc axis. `modulus_hint` (Pa) is a P-wave-like modulus
    /// of the material that bounds the servo gain before any contact stiffness is measured
    /// (required > 0 for servo tests only).
    pub fn new(
        cfg: &LoadingConfig,
        bbox_min: Vec3,
        bbox_max: Vec3,
        particles: &mut ParticleSet,
        modulus_hint: f64,
    ) -> Result<(Controller, Boundary), LoadingError> {
        let mut v = Validator::default();
        cfg.validate(&mut v, "loading");
        if let Some((field, message)) = v.errors.into_iter().next() {
            return Err(LoadingError::Config { field, message });
        }
        let l0 = bbox_max - bbox_min;
        if !(0..3).all(|k| bbox_min[k].is_finite() && bbox_max[k].is_finite() && l0[k] > 0.0) {
            return Err(LoadingError::BadBounds {
                min: [bbox_min[0], bbox_min[1], bbox_min[2]],
                max: [bbox_max[0], bbox_max[1], bbox_max[2]],
            });
        }
        let lateral = |a: usize| {
            let [b, c] = others(a);
            [a, b, c]
        };
        let mut c = Controller {
            fit_scratch: Default::default(),
            kind: Kind::Free,
            name: cfg.name(),
            axes: [1, 0, 2],
            l0,
            speed: 0.0,
            rate: None,
            ramp_time: 0.0,
            t_start: None,
            servo: ServoConfig::default(),
            modulus: modulus_hint,
            stage: Stage::Axial,
            settle_count: 0,
            stage_start: None,
            stage_steps: 0,
            friction: 0.0,
            gauge: 0.0,
        };
        let set_rate = |c: &mut Controller, r: Rate, ramp: f64, len: f64| {
            c.rate = Some(r);
            c.ramp_time = ramp;
            c.speed = speed_of(r, len);
        };
        match cfg {
            LoadingConfig::Uniaxial {
                axis,
                rate,
                ramp_time,
                platen_friction,
            } => {
                c.kind = Kind::Uniaxial;
                c.axes = lateral(axis.index());
                c.friction = *platen_friction;
                set_rate(&mut c, *rate, *ramp_time, l0[axis.index()]);
            }
            LoadingConfig::Triaxial {
                axis,
                rate,
                confining,
                ramp_time,
                servo,
                platen_friction,
            } => {
                c.kind = Kind::Triaxial {
                    confining: *confining,
                };
                c.axes = lateral(axis.index());
                c.servo = servo.clone();
                c.friction = *platen_friction;
                set_rate(&mut c, *rate, *ramp_time, l0[axis.index()]);
            }
            LoadingConfig::TrueTriaxial {
                axis1,
                axis2,
                sigma2,
                sigma3,
                rate,
                ramp_time,
                servo,
                platen_friction,
            } => {
                let (a1, a2) = (axis1.index(), axis2.index());
                c.kind = Kind::TrueTriaxial {
                    sigma2: *sigma2,
                    sigma3: *sigma3,
                };
                c.axes = [a1, a2, 3 - a1 - a2];
                c.servo = servo.clone();
                c.friction = *platen_friction;
                set_rate(&mut c, *rate, *ramp_time, l0[a1]);
            }
            LoadingConfig::DirectTension {
                axis,
                rate,
                grip,
                ramp_time,
            } => {
                let a = axis.index();
                let half = 0.5 * l0[a];
                if *grip >= half {
                    return Err(LoadingError::GripTooThick {
                        grip: *grip,
                        half,
                        axis: *axis,
                    });
                }
                c.kind = Kind::DirectTension { grip: *grip };
                c.axes = lateral(a);
                c.gauge = l0[a] - 2.0 * grip;
                let gauge = c.gauge;
                set_rate(&mut c, *rate, *ramp_time, gauge);
            }
            LoadingConfig::Brazilian {
                axis,
                rate,
                ramp_time,
                disc_axis,
                platen_friction,
            } => {
                let a = axis.index();
                let d = find_disc_axis(
                    &particles.pos,
                    &particles.radius,
                    &bbox_min,
                    &bbox_max,
                    a,
                    disc_axis.map(Axis::index),
                )
                .map_err(LoadingError::NotCylinder)?;
                c.kind = Kind::Brazilian { disc_axis: d };
                c.axes = lateral(a);
                c.friction = *platen_friction;
                set_rate(&mut c, *rate, *ramp_time, l0[a]);
            }
            LoadingConfig::Hydrostatic { pressure, servo } => {
                c.kind = Kind::Hydrostatic {
                    pressure: *pressure,
                };
                c.servo = servo.clone();
            }
            LoadingConfig::Free => {
                c.kind = Kind::Free;
            }
        }
        c.stage = c.kind.first_stage();
        if c.uses_servo() && !(modulus_hint.is_finite() && modulus_hint > 0.0) {
            return Err(LoadingError::BadModulus(modulus_hint));
        }

        // Build the boundary.
        let mut b = Boundary::default();
        for k in 0..3 {
            if c.mode(k) != Mode::None {
                for (side, pos) in [(Side::Low, bbox_min[k]), (Side::High, bbox_max[k])] {
                    let mut w = Wall::new(k, side, pos);
                    if k == c.axes[0] {
                        w.friction = c.friction;
                    }
                    b.walls.push(w);
                }
            }
        }
        if let Some(grip) = c.kind.grip() {
            let a = c.axes[0];
            let (lo_face, hi_face) = (bbox_min[a], bbox_max[a]);
            let (mut n_lo, mut n_hi) = (0usize, 0usize);
            for (f, x) in particles.flags.iter_mut().zip(&particles.pos) {
                *f &= !(flags::GRIP_LOW | flags::GRIP_HIGH);
                if x[a] <= lo_face + grip {
                    *f |= flags::GRIP_LOW;
                    n_lo += 1;
                } else if x[a] >= hi_face - grip {
                    *f |= flags::GRIP_HIGH;
                    n_hi += 1;
                }
            }
            for (n, side, face) in [(n_lo, "low", lo_face), (n_hi, "high", hi_face)] {
                if n == 0 {
                    return Err(LoadingError::EmptyGrip {
                        side,
                        grip,
                        axis: axis_of(a),
                        face,
                    });
                }
            }
            for flag in [flags::GRIP_LOW, flags::GRIP_HIGH] {
                b.grips.push(Grip {
                    flag,
                    vel: Vec3::zeros(),
                    force: Vec3::zeros(),
                    displacement: Vec3::zeros(),
                });
            }
        }
        Ok((c, b))
    }
}
