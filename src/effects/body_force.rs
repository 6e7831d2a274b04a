//! A uniform body force per unit volume `b` (N/m³), e.g. a seepage force: every particle gets
//! `F_i += b·V_i` with `V_i = m_i/ρ` its share of the solid volume (stage `Force`). Written
//! once on [`BodyState`], so every method runs it.

use saxum_core::effect::{BodyState, Effect, EffectKind, EffectParams, Stage, StageMask};
use saxum_core::scene::Validator;
use saxum_core::Vec3;
use serde::{Deserialize, Serialize};

/// `BodyForce(b: (bx, by, bz))`: force per unit volume (N/m³).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyForce {
    /// Force per unit volume (N/m³).
    pub b: [f64; 3],
}

impl EffectParams for BodyForce {
    fn name(&self) -> &'static str {
        "BodyForce"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        let b = self.b;
        v.check(&format!("{path}.b"), b.iter().all(|x| x.is_finite()), || {
            format!("must be finite, got {b:?}")
        });
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Body(Box::new(*self))
    }
}

impl Effect<dyn BodyState> for BodyForce {
    fn name(&self) -> &'static str {
        "BodyForce"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::Force)
    }
    fn apply(&mut self, _stage: Stage, s: &mut (dyn BodyState + 'static), dt: f64) {
        let per_mass = Vec3::from(self.b) / s.density();
        saxum_core::effects::gravity::body_work(s, per_mass, dt);
        let p = s.particles_mut();
        for (f, m) in p.force.iter_mut().zip(&p.mass) {
            *f += per_mass * *m;
        }
    }
}
