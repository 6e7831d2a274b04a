//! Uniform gravity: a body force `F_i += m_i·g` on every particle (stage `Force`). Its work
//! enters the energy account ([`body_work`]).

use crate::effect::{BodyState, Effect, EffectKind, EffectParams, Stage, StageMask};
use crate::scene::Validator;
use crate::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// `Gravity(g: (gx, gy, gz))`: the acceleration of gravity (m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gravity {
    /// Acceleration vector (m/s²).
    pub g: [f64; 3],
}

impl EffectParams for Gravity {
    fn name(&self) -> &'static str {
        "Gravity"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        let g = self.g;
        v.check(
            &format!("{path}.g"),
            g.iter().all(|x| x.is_finite()),
            || format!("must be finite, got {g:?}"),
        );
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        v.plausible(
            &crate::scene::plausible::GRAVITY,
            &format!("{path}.g"),
            norm,
        );
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Body(Box::new(*self))
    }
}

/// Adds to the state the work of a uniform acceleration `a` (m/s²) over the step just
/// drifted: at stage `Force` each particle moved by `v_i·dt` (v the mid-step velocity), so
/// `W = dt · a·Σ m_i v_i` (J), summed in slot order.
pub fn body_work(s: &mut (dyn BodyState + 'static), a: Vec3, dt: f64) {
    let p = s.particles();
    let momentum = p
        .vel
        .iter()
        .zip(&p.mass)
        .fold(Vec3::zeros(), |acc, (v, m)| acc + v * *m);
    s.add_body_work(dt * a.dot(&momentum));
}

impl Effect<dyn BodyState> for Gravity {
    fn name(&self) -> &'static str {
        "Gravity"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::Force)
    }
    fn apply(&mut self, _stage: Stage, s: &mut (dyn BodyState + 'static), dt: f64) {
        let g = Vec3::from(self.g);
        body_work(s, g, dt);
        let p = s.particles_mut();
        let mass = &p.mass;
        p.force
            .par_iter_mut()
            .zip(mass.par_iter())
            .for_each(|(f, m)| *f += g * *m);
    }
}
