//! Uniform gravity: a body force `F_i += m_i·g` on every particle (stage `Force`). Its work is
//! not part of the energy account.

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

impl Effect<dyn BodyState> for Gravity {
    fn name(&self) -> &'static str {
        "Gravity"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::Force)
    }
    fn apply(&mut self, _stage: Stage, s: &mut (dyn BodyState + 'static), _dt: f64) {
        let g = Vec3::from(self.g);
        let p = s.particles_mut();
        let mass = &p.mass;
        p.force
            .par_iter_mut()
            .zip(mass.par_iter())
            .for_each(|(f, m)| *f += g * *m);
    }
}
