//! Mass-proportional viscous damping at a fraction of critical of the reference mode:
//! `F_i ← F_i − c·m_i·v_i` (and `T_i ← T_i − c·I_i·ω_i` when rotation is allocated),
//! `c = 2·ratio·ω_ref`, ω_ref the lowest specimen mode `π·sqrt(E/ρ)/L_max` (a free bar as long
//! as the largest specimen extent). Energy removed per step `Σ c·m·|v|²·dt` (plus the spin
//! part), summed in fixed chunks. Stage `PostForce` (after all forces, before the second kick).

use super::chunked;
use crate::effect::{BodyState, Effect, EffectKind, EffectParams, Stage, StageMask};
use crate::scene::Validator;
use serde::{Deserialize, Serialize};

/// `ViscousDamping(ratio: 0.05)`: the fraction of critical damping of the reference mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViscousDamping {
    /// Fraction of critical damping (≥ 0).
    pub ratio: f64,
}

impl EffectParams for ViscousDamping {
    fn name(&self) -> &'static str {
        "ViscousDamping"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        let r = self.ratio;
        v.check(&format!("{path}.ratio"), r.is_finite() && r >= 0.0, || {
            format!("must be >= 0, got {r}")
        });
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Body(Box::new(Damper {
            ratio: self.ratio,
            partial: Vec::new(),
        }))
    }
}

/// The run-time damper (per-chunk energy buffer).
struct Damper {
    ratio: f64,
    partial: Vec<f64>,
}

impl Effect<dyn BodyState> for Damper {
    fn name(&self) -> &'static str {
        "ViscousDamping"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::PostForce)
    }
    fn apply(&mut self, _stage: Stage, s: &mut (dyn BodyState + 'static), dt: f64) {
        let c = 2.0 * self.ratio * s.omega_ref();
        let p = s.particles_mut();
        let (vel, mass) = (&p.vel, &p.mass);
        let e = chunked(&mut self.partial, &mut p.force, |base, fc| {
            let mut e = 0.0;
            for (k, f) in fc.iter_mut().enumerate() {
                let i = base + k;
                let d = vel[i] * (c * mass[i]);
                *f -= d;
                e += d.dot(&vel[i]);
            }
            e
        });
        let mut er = 0.0;
        if p.has_rotation() {
            let (w, inertia) = (&p.angvel, &p.inertia);
            er = chunked(&mut self.partial, &mut p.torque, |base, tc| {
                let mut e = 0.0;
                for (k, t) in tc.iter_mut().enumerate() {
                    let i = base + k;
                    let d = w[i] * (c * inertia[i]);
                    *t -= d;
                    e += d.dot(&w[i]);
                }
                e
            });
        }
        s.add_damped((e + er) * dt);
    }
}
