//! The bonded DEM's own effects, and the effect list of a DEM scene.
//!
//! * [`Rotation`] — rotational degrees of freedom (allocates ω, torque, inertia 2/5·m·R²);
//!   it runs in no stage, it only declares [`Needs::ROTATION`]. Without it spheres do not
//!   rotate, no rotational array exists and the kernel is compiled without rotational terms.
//! * [`LocalDamping`] — Cundall's non-viscous local damping (seed 001, Scholtès & Donzé 2013;
//!   Cundall 1987): per component of force and torque, `F_k ← F_k − λ·sign(ṽ_k)·|F_k|`. By
//!   default ([`DampingForm::StepVelocity`], Yade's `NewtonIntegrator::cundallDamp2nd`) ṽ is
//!   the velocity predicted at the force's time, `ṽ_k = v_k + ½dt·F_k/m` from the mid-step
//!   velocity v (the one the second kick starts from; ω and T/I for the spins); with
//!   [`DampingForm::MidStep`] ṽ = v. Energy removed per step: `Σ λ·|F_k|·|ṽ_k|·dt`. Stage
//!   `PostForce`, after the other `PostForce` effects: the solver runs it fused with the
//!   second half kick ([`LocalDamper::damp_kick`]: damping and kick chunk by chunk while the
//!   chunk is in cache), bitwise the same as the effect followed by the kick; `saxum info`
//!   lists it as fused.
//!
//! The body effects written once for every method ([`saxum_core::effects`]: gravity, viscous
//! damping, ...) run on [`DemState`] through [`BodyState`]. [`accepts`] and [`build`] are the
//! registration: the DEM runs the types listed in `own` and every body effect.
//! Energy sums run over fixed-size particle chunks summed sequentially, so the account does
//! not depend on the number of threads.

use crate::DemError;
use rayon::prelude::*;
use saxum_core::effect::{build_list, ListError, Owned, Placement};
use saxum_core::effects::{chunked, CHUNK};
use saxum_core::particles::flags;
use saxum_core::scene::Validator;
use saxum_core::simd;
use saxum_core::{
    ActiveEffect, BodyState, Effect, EffectKind, EffectParams, EffectSet, Needs, ParticleSet,
    Stage, StageMask,
};
use serde::{Deserialize, Serialize};
use std::any::Any;

/// Particles whose velocity is prescribed (not integrated): their `1/m` and `1/I` are 0.
pub(crate) const PRESCRIBED: u8 = flags::FIXED | flags::GRIP_LOW | flags::GRIP_HIGH;

/// Fills `out` with `1/x_i` repeated for the three components of each particle (`x`: masses
/// or moments of inertia), 0 for prescribed particles: the factors of the kicks.
pub(crate) fn inverse_per_component(x: &[f64], particle_flags: &[u8], out: &mut Vec<f64>) {
    out.clear();
    out.extend((0..3 * x.len()).map(|j| {
        if particle_flags[j / 3] & PRESCRIBED == 0 {
            1.0 / x[j / 3]
        } else {
            0.0
        }
    }));
}

/// The solver state that effects act on.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct DemState {
    /// The particles.
    pub particles: ParticleSet,
    /// Energy removed by damping so far (J).
    pub damped: f64,
    /// Work of body forces so far (J).
    pub body_work: f64,
    /// Reference angular frequency of the lowest specimen mode (rad/s), for viscous damping.
    pub omega_ref: f64,
    /// Density of the spheres (kg/m³).
    pub density: f64,
}

impl BodyState for DemState {
    fn particles_mut(&mut self) -> &mut ParticleSet {
        &mut self.particles
    }
    fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    fn omega_ref(&self) -> f64 {
        self.omega_ref
    }
    fn density(&self) -> f64 {
        self.density
    }
    fn add_damped(&mut self, energy: f64) {
        self.damped += energy;
    }
    fn add_body_work(&mut self, energy: f64) {
        self.body_work += energy;
    }
}

/// The velocity whose sign Cundall's local damping opposes, per component k, with the
/// undamped acceleration `a_k = F_k/m` at the force's time t and the velocity `v_k(t − dt/2)`
/// that the kick with `a_k` starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum DampingForm {
    /// Yade's `NewtonIntegrator::cundallDamp2nd`: `a_k ← a_k·(1 − λ·sign(a_k·(v_k + ½dt·a_k)))`,
    /// the sign of the velocity predicted at time t (second order in dt).
    #[default]
    StepVelocity,
    /// The first-order form `F_k ← F_k − λ·|F_k|·sign(v_k(t − dt/2))` with the mid-step
    /// velocity (Yade's `cundallDamp1st`).
    MidStep,
}

/// `Rotation`: rotational degrees of freedom of the spheres.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Rotation;

impl EffectParams for Rotation {
    fn name(&self) -> &'static str {
        "Rotation"
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Method(self)
    }
}

impl Effect<DemState> for Rotation {
    fn name(&self) -> &'static str {
        "Rotation"
    }
    fn stages(&self) -> StageMask {
        StageMask::NONE
    }
    fn needs(&self) -> Needs {
        Needs::ROTATION
    }
    fn apply(&mut self, _stage: Stage, _state: &mut DemState, _dt: f64) {}
}

/// `LocalDamping(lambda: 0.4)`: Cundall's local damping with coefficient λ (seed 001: 0.4),
/// the sign taken from the velocity chosen by `form`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalDamping {
    /// Damping coefficient λ in [0, 1).
    pub lambda: f64,
    /// Which velocity gives the sign (default: Yade's [`DampingForm::StepVelocity`]).
    #[serde(default)]
    pub form: DampingForm,
}

impl EffectParams for LocalDamping {
    fn name(&self) -> &'static str {
        "LocalDamping"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        let l = self.lambda;
        v.check(&format!("{path}.lambda"), (0.0..1.0).contains(&l), || {
            format!("must be in [0, 1), got {l}")
        });
    }
    fn kind(&self) -> EffectKind<'_> {
        EffectKind::Method(self)
    }
}

/// The run-time Cundall damper (reused buffers).
#[derive(Debug, Clone, Default)]
pub struct LocalDamper {
    /// λ in [0, 1).
    pub lambda: f64,
    /// Which velocity gives the sign.
    pub form: DampingForm,
    partial: Vec<f64>,
    inv: Vec<f64>,
}

impl LocalDamper {
    /// Local damping with coefficient `lambda` in the given form.
    pub fn new(lambda: f64, form: DampingForm) -> Self {
        LocalDamper {
            lambda,
            form,
            partial: Vec::new(),
            inv: Vec::new(),
        }
    }

    /// The factor of `F_k·(1/m)` in the velocity whose sign is opposed: `½dt` for
    /// [`DampingForm::StepVelocity`], 0 for [`DampingForm::MidStep`].
    fn lead(&self, dt: f64) -> f64 {
        match self.form {
            DampingForm::StepVelocity => 0.5 * dt,
            DampingForm::MidStep => 0.0,
        }
    }
}

/// Cundall's local damping on flat force components `f` (velocity components `v`, inverse
/// masses `w`): `f_k −= λ|f_k|·sign(ṽ_k)`, `ṽ_k = v_k + f_k·(lead·w_k)`; returns the
/// dissipated power `Σ λ|f_k||ṽ_k|`. Branch-free (the velocity signs are random, so branches
/// would mispredict about half the time): `f − copysign(d, ṽ)` is exactly `f − d` or `f + d`,
/// and `ṽ = ±0` (or NaN) leaves `f` unchanged. The power is summed in 8 interleaved partial
/// sums (combined in a fixed order), so the loop vectorises instead of waiting on one serial
/// sum.
#[inline(always)]
fn cundall(f: &mut [f64], v: &[f64], w: &[f64], lambda: f64, lead: f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let one = |f: f64, v: f64, w: f64| damped(f, v + f * (lead * w), lambda);
    let mut fc = f.chunks_exact_mut(8);
    let mut vc = v.chunks_exact(8);
    let mut wc = w.chunks_exact(8);
    for ((f8, v8), w8) in (&mut fc).zip(&mut vc).zip(&mut wc) {
        // Whole 8-value arrays (loads, selects, one store), which LLVM turns into vector
        // code; through `&mut` per element it stayed scalar.
        let f8: &mut [f64; 8] = f8.try_into().expect("chunk of 8");
        let v8: &[f64; 8] = v8.try_into().expect("chunk of 8");
        let w8: &[f64; 8] = w8.try_into().expect("chunk of 8");
        let mut out = [0.0f64; 8];
        for l in 0..8 {
            let (o, e) = one(f8[l], v8[l], w8[l]);
            out[l] = o;
            acc[l] += e;
        }
        *f8 = out;
    }
    let rest = fc
        .into_remainder()
        .iter_mut()
        .zip(vc.remainder())
        .zip(wc.remainder());
    for (l, ((f, &v), &w)) in rest.enumerate() {
        let (o, e) = one(*f, v, w);
        *f = o;
        acc[l] += e;
    }
    total(acc)
}

/// One component of [`cundall`]: the damped force `f − λ|f|·sign(s)` and the dissipated power
/// `λ|f||s|`, `s` the velocity whose sign is opposed.
#[inline(always)]
fn damped(f: f64, s: f64, lambda: f64) -> (f64, f64) {
    let d = lambda * f.abs();
    let c = if s.abs() > 0.0 { d.copysign(s) } else { 0.0 };
    (f - c, d * s.abs())
}

/// The partial sums of the power, combined in a fixed order.
#[inline(always)]
fn total(acc: [f64; 8]) -> f64 {
    let mut e = 0.0;
    for a in acc {
        e += a;
    }
    e
}

/// [`cundall`] on `f` (velocity components `v`) and the half kick `v += f·(h·w)` with the
/// damped force (`w` = 1/m or 1/I per component), in one vector loop (each component is
/// damped, then kicked, before the next is read); returns the dissipated power. Bitwise the
/// same as [`cundall`] followed by the kick.
#[inline(always)]
fn cundall_kick(f: &mut [f64], v: &mut [f64], w: &[f64], lambda: f64, lead: f64, h: f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let one = |f: f64, v: f64, w: f64| damped(f, v + f * (lead * w), lambda);
    let mut fc = f.chunks_exact_mut(8);
    let mut vc = v.chunks_exact_mut(8);
    let mut wc = w.chunks_exact(8);
    for ((f8, v8), w8) in (&mut fc).zip(&mut vc).zip(&mut wc) {
        let f8: &mut [f64; 8] = f8.try_into().expect("chunk of 8");
        let v8: &mut [f64; 8] = v8.try_into().expect("chunk of 8");
        let w8: &[f64; 8] = w8.try_into().expect("chunk of 8");
        let (mut fo, mut vo) = ([0.0f64; 8], [0.0f64; 8]);
        for l in 0..8 {
            let (o, e) = one(f8[l], v8[l], w8[l]);
            fo[l] = o;
            acc[l] += e;
            vo[l] = v8[l] + o * (h * w8[l]);
        }
        *f8 = fo;
        *v8 = vo;
    }
    let rest = fc
        .into_remainder()
        .iter_mut()
        .zip(vc.into_remainder().iter_mut())
        .zip(wc.remainder());
    for (l, ((f, v), &w)) in rest.enumerate() {
        let (o, e) = one(*f, *v, w);
        *f = o;
        acc[l] += e;
        *v += o * (h * w);
    }
    total(acc)
}

impl Effect<DemState> for LocalDamper {
    fn name(&self) -> &'static str {
        "LocalDamping"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::PostForce)
    }
    fn apply(&mut self, _stage: Stage, s: &mut DemState, dt: f64) {
        let (lambda, lead) = (self.lambda, self.lead(dt));
        let p = &mut s.particles;
        // 1/m per component, 0 for prescribed particles (as the solver's kicks use).
        let mut inv = std::mem::take(&mut self.inv);
        inverse_per_component(&p.mass, &p.flags, &mut inv);
        let vel = crate::flat(&p.vel);
        let e = chunked(&mut self.partial, &mut p.force, |base, fc| {
            let r = 3 * base..3 * (base + fc.len());
            simd::run(
                #[inline(always)]
                || cundall(crate::flat_mut(fc), &vel[r.clone()], &inv[r], lambda, lead),
            )
        });
        let mut er = 0.0;
        if p.has_rotation() {
            inverse_per_component(&p.inertia, &p.flags, &mut inv);
            let w = crate::flat(&p.angvel);
            er = chunked(&mut self.partial, &mut p.torque, |base, tc| {
                let r = 3 * base..3 * (base + tc.len());
                simd::run(
                    #[inline(always)]
                    || cundall(crate::flat_mut(tc), &w[r.clone()], &inv[r], lambda, lead),
                )
            });
        }
        self.inv = inv;
        s.damped += (e + er) * dt;
    }
}

impl LocalDamper {
    /// The damping followed by the second half kick `v += F/m·h`, `ω += T/I·h`, both on one
    /// fixed chunk before the next (`inv_m`, `inv_i`: 1/m, 1/I per component, zero for prescribed
    /// particles; `inv_i` unused without rotation); adds the dissipated energy to
    /// `s.damped`. Same result, bit for bit, as [`Effect::apply`] then the kick.
    pub fn damp_kick(&mut self, s: &mut DemState, inv_m: &[f64], inv_i: &[f64], h: f64, dt: f64) {
        let (lambda, lead) = (self.lambda, self.lead(dt));
        let p = &mut s.particles;
        let n = p.len();
        let nchunk = n.div_ceil(CHUNK);
        if self.partial.len() != 2 * nchunk {
            self.partial.resize(2 * nchunk, 0.0);
        }
        let (pf, pt) = self.partial.split_at_mut(nchunk);
        let flat_run = |f: &mut [f64], v: &mut [f64], w: &[f64], part: &mut [f64]| {
            f.par_chunks_mut(3 * CHUNK)
                .zip(v.par_chunks_mut(3 * CHUNK))
                .zip(w.par_chunks(3 * CHUNK))
                .zip(part.par_iter_mut())
                .for_each(|(((f, v), w), e)| {
                    *e = simd::run(
                        #[inline(always)]
                        || cundall_kick(f, v, w, lambda, lead, h),
                    )
                });
        };
        flat_run(
            crate::flat_mut(&mut p.force),
            crate::flat_mut(&mut p.vel),
            inv_m,
            pf,
        );
        let e: f64 = pf.iter().sum();
        let mut er = 0.0;
        if p.has_rotation() {
            flat_run(
                crate::flat_mut(&mut p.torque),
                crate::flat_mut(&mut p.angvel),
                inv_i,
                pt,
            );
            er = pt.iter().sum();
        }
        s.damped += (e + er) * dt;
    }
}

/// The effects of a DEM scene, built once at setup.
pub struct Built {
    /// The effects that run through the stage lists.
    pub set: EffectSet<DemState>,
    /// Local damping, run fused with the second half kick.
    pub local: Option<LocalDamper>,
    /// Every active effect with where it runs, in scene order.
    pub active: Vec<ActiveEffect>,
}

/// The DEM's own effects (the types this method registers).
enum Own {
    Rotation,
    LocalDamping(LocalDamping),
}

/// Recognises the DEM's own effect types: one line per effect.
fn own(params: &dyn Any) -> Option<Own> {
    if params.is::<Rotation>() {
        Some(Own::Rotation)
    } else {
        params
            .downcast_ref::<LocalDamping>()
            .map(|l| Own::LocalDamping(*l))
    }
}

/// True when the DEM runs this effect: one of its own types or a body effect.
pub fn accepts(e: &dyn EffectParams) -> bool {
    match e.kind() {
        EffectKind::Body(_) => true,
        EffectKind::Method(any) => own(any).is_some(),
    }
}

/// Builds the effects of a scene list (scene order; `effects[k]` in errors).
pub fn build(list: &[&dyn EffectParams]) -> Result<Built, DemError> {
    let mut local = None;
    let (set, active) = build_list::<DemState>(list, |any| {
        Some(match own(any)? {
            Own::Rotation => Owned::Staged(Box::new(Rotation)),
            Own::LocalDamping(l) => {
                let d = LocalDamper::new(l.lambda, l.form);
                let p = Placement::Fused(d.stages(), "the second half kick");
                local = Some(d);
                Owned::Kept(p)
            }
        })
    })
    .map_err(|e| match e {
        ListError::Duplicate(n) => DemError::DuplicateEffect(n),
        ListError::Invalid(field, message) => DemError::Config { field, message },
        ListError::Unsupported(n) => DemError::UnsupportedEffect(n),
    })?;
    Ok(Built { set, local, active })
}

#[cfg(test)]
mod tests {
    use super::*;
    use saxum_core::rng::unit;
    use saxum_core::Vec3;

    /// The fused damping + half kick gives, bit for bit, the damping effect followed by the
    /// kick `v += F·(h/m)`: forces, torques, velocities, spins and the dissipated energy;
    /// over several chunks (with a partial last one) and with zero velocity components.
    #[test]
    fn fused_damping_kick_matches_effect_then_kick() {
        fused_matches(DampingForm::StepVelocity);
        fused_matches(DampingForm::MidStep);
    }

    fn fused_matches(form: DampingForm) {
        let n = 2 * CHUNK + 37;
        let u = |i: usize, k: u64| unit(11, 4, i as u64, k) - 0.5;
        let centers: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(u(i, 0), u(i, 1), u(i, 2)))
            .collect();
        let radii: Vec<f64> = (0..n).map(|i| 1e-3 * (1.5 + u(i, 3))).collect();
        let mut p = ParticleSet::from_spheres(&centers, &radii, 2500.0);
        p.enable_rotation();
        for i in 0..n {
            p.force[i] = Vec3::new(u(i, 4), u(i, 5), u(i, 6)) * 10.0;
            p.torque[i] = Vec3::new(u(i, 7), u(i, 8), u(i, 9)) * 1e-3;
            p.vel[i] = Vec3::new(u(i, 10), u(i, 11), if i % 7 == 0 { 0.0 } else { u(i, 12) });
            p.angvel[i] = Vec3::new(u(i, 13), u(i, 14), u(i, 15)) * 100.0;
        }
        let rep = |x: &[f64]| -> Vec<f64> { (0..3 * n).map(|j| 1.0 / x[j / 3]).collect() };
        let (inv_m, inv_i) = (rep(&p.mass), rep(&p.inertia));
        let mut a = DemState {
            particles: p,
            damped: 0.0,
            body_work: 0.0,
            omega_ref: 1.0,
            density: 2500.0,
        };
        let mut b = a.clone();
        let (h, dt) = (0.5e-7, 1e-7);
        let mut d = LocalDamper::new(0.4, form);
        d.apply(Stage::PostForce, &mut a, dt);
        {
            let p = &mut a.particles;
            for (y, (x, w)) in crate::flat_mut(&mut p.vel)
                .iter_mut()
                .zip(crate::flat(&p.force).iter().zip(&inv_m))
            {
                *y += x * (h * w);
            }
            for (y, (x, w)) in crate::flat_mut(&mut p.angvel)
                .iter_mut()
                .zip(crate::flat(&p.torque).iter().zip(&inv_i))
            {
                *y += x * (h * w);
            }
        }
        LocalDamper::new(0.4, form).damp_kick(&mut b, &inv_m, &inv_i, h, dt);
        assert!(a.damped > 0.0);
        assert_eq!(a.damped.to_bits(), b.damped.to_bits());
        let (pa, pb) = (&a.particles, &b.particles);
        for (x, y) in [
            (&pa.force, &pb.force),
            (&pa.torque, &pb.torque),
            (&pa.vel, &pb.vel),
            (&pa.angvel, &pb.angvel),
        ] {
            assert!(x.iter().zip(y).all(|(x, y)| x == y));
        }
    }

    /// Issue 19, point 5: the sign of Cundall's damping. A particle moving slowly along +x
    /// (v = 1e-6 m/s) under a force that reverses it within the half step (½dt·F/m = −1e-3
    /// m/s): Yade's form (`StepVelocity`) damps against the predicted velocity (negative):
    /// `F − λ|F|·sign(v + ½dt·F/m)` = F + λ|F| (|F| reduced by λ); the mid-step form
    /// damps against v > 0 and gives F − λ|F| (|F| increased by λ).
    #[test]
    fn damping_sign_follows_the_predicted_velocity() {
        let mut p = ParticleSet::from_spheres(&[Vec3::zeros()], &[1e-3], 2500.0);
        let dt = 1e-6;
        let m = p.mass[0];
        let f = -1e-3 * m / (0.5 * dt);
        p.force[0] = Vec3::new(f, 0.0, 0.0);
        p.vel[0] = Vec3::new(1e-6, 0.0, 0.0);
        let st = DemState {
            particles: p,
            damped: 0.0,
            body_work: 0.0,
            omega_ref: 1.0,
            density: 2500.0,
        };
        for (form, want) in [
            (DampingForm::StepVelocity, f + 0.4 * f.abs()),
            (DampingForm::MidStep, f - 0.4 * f.abs()),
        ] {
            let mut s = st.clone();
            LocalDamper::new(0.4, form).apply(Stage::PostForce, &mut s, dt);
            let got = s.particles.force[0].x;
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "{form:?}: {got} vs {want}"
            );
        }
    }
}
