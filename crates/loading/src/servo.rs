//! The servo of the stress-controlled wall pairs: the inward wall speed from the load error
//! and the contact stiffness, the ramped targets of a stress-path stage and the settle test
//! that ends a stage (see "Servo law" in the crate docs).

use crate::program::{ramp_factor, Mode, Stage};
use crate::Controller;
use saxum_core::{Boundary, Side};

impl Controller {
    /// Stage complete? Updates the settle counter from the current measurements.
    pub(crate) fn update_settle(&mut self, b: &Boundary) -> bool {
        let tol = self.servo.tolerance;
        let ok = (0..3).all(|k| match self.mode(k) {
            Mode::Servo(t) => (self.stress_on(b, k) - t).abs() <= tol * t.abs(),
            _ => true,
        });
        if ok {
            self.settle_count += 1;
        } else {
            self.settle_count = 0;
        }
        self.settle_count >= self.servo.settle_steps
    }

    /// The servo target of axis `k` at `time`: `target` itself in the axial stage or without
    /// a ramp; during a stress-path stage with `servo.ramp_time` > 0 the ramp from the
    /// stage's starting stress `s0` to it, `s0 + (target − s0)·(1 − cos(π·τ))/2`.
    pub(crate) fn ramped_target(&self, k: usize, target: f64, time: f64) -> f64 {
        let ramp = self.servo.ramp_time;
        match self.stage_start {
            Some((t0, s0)) if ramp > 0.0 && self.stage != Stage::Axial => {
                s0[k] + (target - s0[k]) * ramp_factor(time - t0, ramp)
            }
            _ => target,
        }
    }

    /// Inward wall speed of the servo on axis `k` (m/s), see the crate docs.
    pub(crate) fn servo_speed(&self, b: &Boundary, k: usize, target: f64, dt: f64) -> f64 {
        let (Some(lo), Some(hi)) = (b.wall(k, Side::Low), b.wall(k, Side::High)) else {
            return 0.0;
        };
        let area = self.area(b, k);
        let len = hi.pos - lo.pos;
        let load = 0.5 * (lo.normal_load() + hi.normal_load());
        let df = load - target * area;
        let k_wall = 0.5 * (lo.stiffness + hi.stiffness);
        let k_hint = 2.0 * self.modulus * area / len.max(f64::MIN_POSITIVE);
        let kk = k_wall.max(k_hint);
        if !(df.is_finite() && kk.is_finite() && kk > 0.0 && dt > 0.0) {
            return 0.0;
        }
        let v = -self.servo.gain * df / (kk * dt);
        match self.servo.max_velocity {
            Some(m) => v.clamp(-m, m),
            None => v,
        }
    }
}
