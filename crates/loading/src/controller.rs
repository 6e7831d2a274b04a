//! The [`Controller`] itself: its state, the per-step control of the wall and grip velocities
//! (stage transitions, axial rate ramp, servos, grips), its accessors and its description.

use crate::measure::FitScratch;
use crate::program::{ramp_factor, Kind, Mode, Stage};
use saxum_core::particles::flags;
use saxum_core::scene::{Rate, ServoConfig};
use saxum_core::{Boundary, Vec3};

/// The loading controller of one test: builds the walls and grips, drives them step by step
/// and turns their measurements into curve rows. See the crate docs for the conventions.
///
/// Serialised for checkpoints with its stage, servo and ramp state (the fit buffers and the
/// static name are not; [`Controller::restore`] keeps those of the receiving controller).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    /// Reused buffers of the robust lateral-strain fit (no allocation per recorded row).
    #[serde(skip)]
    pub(crate) fit_scratch: std::cell::RefCell<FitScratch>,
    pub(crate) kind: Kind,
    #[serde(skip)]
    pub(crate) name: &'static str,
    /// Coordinate axes of σ1, σ2, σ3.
    pub(crate) axes: [usize; 3],
    /// Initial extents of the specimen (initial wall separations), m.
    pub(crate) l0: Vec3,
    /// Full platen (grip) speed of the loading axis, m/s.
    pub(crate) speed: f64,
    pub(crate) rate: Option<Rate>,
    pub(crate) ramp_time: f64,
    pub(crate) t_start: Option<f64>,
    pub(crate) servo: ServoConfig,
    pub(crate) modulus: f64,
    pub(crate) stage: Stage,
    pub(crate) settle_count: u64,
    /// Start time of the current servo stage and the stress of each coordinate axis then
    /// (the start of the target ramp, `servo.ramp_time`); `None` before the first control.
    pub(crate) stage_start: Option<(f64, [f64; 3])>,
    /// Control steps spent in the current stress-path stage.
    pub(crate) stage_steps: u64,
    pub(crate) friction: f64,
    /// Gauge length of direct tension (m).
    pub(crate) gauge: f64,
}

/// Names of the coordinate axes.
pub(crate) const AXIS_NAME: [&str; 3] = ["x", "y", "z"];

/// The two coordinate axes other than `a`, in increasing order.
pub(crate) fn others(a: usize) -> [usize; 2] {
    match a {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

fn fmt_pa(x: f64) -> String {
    format!("{:.4} MPa", x * 1e-6)
}

fn fmt_rate(r: Rate) -> String {
    match r {
        Rate::Velocity(v) => format!("{v} m/s per platen"),
        Rate::StrainRate(e) => format!("strain rate {e} 1/s"),
    }
}

impl Controller {
    /// Sets wall and grip velocities for the next step from the last measurements in `b`
    /// (servo, stress path stage, smooth ramp of the axial rate from rest). Called before
    /// `solver.step`; `time` is the simulated time at the start of the step.
    pub fn control(&mut self, b: &mut Boundary, dt: f64, time: f64) {
        // Stage transitions (the settle counter runs in every servo stage).
        let next = self.kind.next_stage(self.stage);
        if self.uses_servo() && self.stage != Stage::Axial {
            let done = self.update_settle(b);
            if let (true, Some(st)) = (done, next) {
                self.stage = st;
                self.settle_count = 0;
                self.stage_start = None;
                self.stage_steps = 0;
            } else {
                self.stage_steps += 1;
            }
        }
        if self.stage_start.is_none() {
            let s0 = std::array::from_fn(|k| {
                let s = self.stress_on(b, k);
                if s.is_finite() {
                    s
                } else {
                    0.0
                }
            });
            self.stage_start = Some((time, s0));
        }
        if self.stage == Stage::Axial && self.t_start.is_none() {
            self.t_start = Some(time);
        }
        let ramp = self
            .t_start
            .map_or(0.0, |t0| ramp_factor(time - t0, self.ramp_time));

        for k in 0..3 {
            let v_in = match self.mode(k) {
                Mode::None => continue,
                Mode::Rate => self.speed * ramp,
                Mode::Servo(target) => {
                    let t = self.ramped_target(k, target, time);
                    self.servo_speed(b, k, t, dt)
                }
            };
            for w in b.walls.iter_mut().filter(|w| w.axis == k) {
                w.vel = w.sign() * v_in;
            }
        }
        if self.kind.grips_ends() {
            let a = self.axes[0];
            let v = self.speed * ramp;
            for g in &mut b.grips {
                let mut vel = Vec3::zeros();
                vel[a] = if g.flag == flags::GRIP_LOW { -v } else { v };
                g.vel = vel;
            }
        }
    }

    /// Coordinate axes of σ1, σ2, σ3.
    pub fn axes(&self) -> [usize; 3] {
        self.axes
    }

    /// Initial extents of the specimen (the initial wall separations), m.
    pub fn initial_extents(&self) -> Vec3 {
        self.l0
    }

    /// Full platen (grip) speed of the loading axis after the ramp (m/s).
    pub fn platen_speed(&self) -> f64 {
        self.speed
    }

    /// Human-readable one-line description of the test.
    pub fn describe(&self) -> String {
        let ax = |i: usize| AXIS_NAME[self.axes[i]];
        let rate = self.rate.map(fmt_rate).unwrap_or_default();
        let ramp = if self.ramp_time > 0.0 {
            format!(", ramp {} s", self.ramp_time)
        } else {
            String::new()
        };
        let fric = if self.friction > 0.0 {
            format!(", platen friction {}", self.friction)
        } else {
            ", frictionless platens".to_string()
        };
        let servo = format!(
            "servo gain {}, tolerance {}%, settle {} steps{}",
            self.servo.gain,
            self.servo.tolerance * 100.0,
            self.servo.settle_steps,
            if self.servo.ramp_time > 0.0 {
                format!(", targets ramped over {} s", self.servo.ramp_time)
            } else {
                String::new()
            }
        );
        let conv = "stresses compression positive, strains shortening positive";
        let body = match &self.kind {
            Kind::Uniaxial => format!(
                "σ1 on {} at {rate}{ramp}{fric}; no lateral walls, areas from the initial \
                 lateral extents",
                ax(0)
            ),
            Kind::Triaxial { confining } => format!(
                "hydrostatic consolidation to {c}, then σ1 on {} at {rate}{ramp}{fric} with \
                 σ2 = σ3 = {c} on {},{} ({servo}); areas from current wall separations",
                ax(0),
                ax(1),
                ax(2),
                c = fmt_pa(*confining)
            ),
            Kind::TrueTriaxial { sigma2, sigma3 } => format!(
                "hydrostatic to σ3 = {}, then σ2 (and σ1) to {} on {}, then σ1 on {} at \
                 {rate}{ramp}{fric} with σ2 on {} and σ3 on {} held ({servo}); areas from \
                 current wall separations",
                fmt_pa(*sigma3),
                fmt_pa(*sigma2),
                ax(1),
                ax(0),
                ax(1),
                ax(2)
            ),
            Kind::DirectTension { grip } => format!(
                "grips of {grip} m at both ends of {} pulled apart at {rate}{ramp}; gauge \
                 length {} m; area from the initial lateral extents; curve.csv σ1, ε1 are \
                 negative in tension, axial() reports tensile stress and extension positive",
                ax(0),
                self.gauge
            ),
            Kind::Brazilian { disc_axis } => format!(
                "disc with axis {}, platens normal to {} at {rate}{ramp}{fric}; σ1 = P/(D·t), \
                 splitting tensile stress 2P/(π·D·t)",
                AXIS_NAME[*disc_axis],
                ax(0)
            ),
            Kind::Hydrostatic { pressure } => format!(
                "six servo walls to {} ({servo}); areas from current wall separations",
                fmt_pa(*pressure)
            ),
            Kind::Free => "no walls, free specimen".to_string(),
        };
        format!("{}: {body}; {conv}", self.name)
    }
}

impl Controller {
    /// Takes over the evolving state of `saved` (a controller of the same scene, deserialised
    /// from a checkpoint: stage, settle and stage counters, ramp and stage start times), keeping
    /// this controller's name and fit buffers, which are not serialised.
    pub fn restore(&mut self, mut saved: Controller) {
        saved.name = self.name;
        saved.fit_scratch = std::mem::take(&mut self.fit_scratch);
        *self = saved;
    }
}
