//! Optional physics of the bonded DEM as [`saxum_core::Effect`]s over [`DemState`].
//!
//! * [`Rotation`] — rotational degrees of freedom (allocates ω, torque, inertia 2/5·m·R²);
//!   it runs in no stage, it only declares [`Needs::ROTATION`]. Without it spheres do not
//!   rotate, no rotational array exists and the kernel is compiled without rotational terms.
//! * [`LocalDamping`] — Cundall's non-viscous local damping (seed 001, Scholtès & Donzé 2013;
//!   Cundall 1987): per component of force and torque, `F_k ← F_k − λ·sign(ṽ_k)·|F_k|`. By
//!   default ([`DampingForm::StepVelocity`], Yade's `NewtonIntegrator::cundallDamp2nd`) ṽ is
//!   the velocity predicted at the force's time, `ṽ_k = v_k + ½dt·F_k/m` from the mid-step
//!   velocity v (the one the second kick starts from; ω and T/I for the spins); with
//!   [`DampingForm::MidStep`] ṽ = v. Energy removed per step: `Σ λ·|F_k|·|ṽ_k|·dt`.
//! * [`ViscousDamping`] — mass-proportional viscous damping `F ← F − c·m·v` (and
//!   `T ← T − c·I·ω`), `c = 2·ratio·ω_ref`; ω_ref is the solver's estimate of the lowest
//!   longitudinal mode of the specimen, `π·sqrt(Y/ρ)/L_max` (a bar of the longest specimen
//!   extent with wave speed sqrt(Y/ρ)); energy removed per step `Σ c·m·|v|²·dt`.
//! * [`Gravity`] — body force `F += m·g`. Its work is not part of the energy account.
//!
//! Stages: damping at `PostForce` (after all forces, before the second kick), gravity at
//! `Force`. The solver applies [`LocalDamping`] fused with the second half kick
//! ([`LocalDamping::damp_kick`]: damping and kick chunk by chunk while the chunk is in cache,
//! instead of two sweeps over the arrays), after
//! the other `PostForce` effects; the result is bitwise that of the effect followed by the
//! kick. Energy sums run over fixed-size particle chunks summed sequentially, so the
//! account does not depend on the number of threads.

use rayon::prelude::*;
use saxum_core::particles::flags;
pub use saxum_core::scene::DampingForm;
use saxum_core::{Effect, Needs, ParticleSet, Stage, StageMask, Vec3};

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

/// Particle chunk of the fixed-order reductions.
pub const CHUNK: usize = 1024;

/// The solver state that effects act on.
#[derive(Debug, Clone, Default)]
pub struct DemState {
    /// The particles.
    pub particles: ParticleSet,
    /// Energy removed by damping so far (J).
    pub damped: f64,
    /// Reference angular frequency of the lowest specimen mode (rad/s), for viscous damping.
    pub omega_ref: f64,
}

/// Rotational degrees of freedom.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rotation;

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

/// Cundall local damping with coefficient λ.
#[derive(Debug, Clone, Default)]
pub struct LocalDamping {
    /// λ in [0, 1).
    pub lambda: f64,
    /// Which velocity gives the sign.
    pub form: DampingForm,
    partial: Vec<f64>,
    inv: Vec<f64>,
}

impl LocalDamping {
    /// Local damping with coefficient `lambda` in the given form.
    pub fn new(lambda: f64, form: DampingForm) -> Self {
        LocalDamping {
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

/// Runs `body` over fixed chunks of `out` in parallel and sums the returned energies in chunk
/// order.
fn chunked<F>(partial: &mut Vec<f64>, out: &mut [Vec3], body: F) -> f64
where
    F: Fn(usize, &mut [Vec3]) -> f64 + Sync,
{
    let nchunk = out.len().div_ceil(CHUNK);
    if partial.len() != nchunk {
        partial.resize(nchunk, 0.0);
    }
    out.par_chunks_mut(CHUNK)
        .zip(partial.par_iter_mut())
        .enumerate()
        .for_each(|(c, (chunk, e))| *e = body(c * CHUNK, chunk));
    partial.iter().sum()
}

impl Effect<DemState> for LocalDamping {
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
            cundall(crate::flat_mut(fc), &vel[r.clone()], &inv[r], lambda, lead)
        });
        let mut er = 0.0;
        if p.has_rotation() {
            inverse_per_component(&p.inertia, &p.flags, &mut inv);
            let w = crate::flat(&p.angvel);
            er = chunked(&mut self.partial, &mut p.torque, |base, tc| {
                let r = 3 * base..3 * (base + tc.len());
                cundall(crate::flat_mut(tc), &w[r.clone()], &inv[r], lambda, lead)
            });
        }
        self.inv = inv;
        s.damped += (e + er) * dt;
    }
}

impl LocalDamping {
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
                .for_each(|(((f, v), w), e)| *e = cundall_kick(f, v, w, lambda, lead, h));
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

/// Mass-proportional viscous damping at a fraction of critical of the reference mode.
#[derive(Debug, Clone, Default)]
pub struct ViscousDamping {
    /// Fraction of critical damping.
    pub ratio: f64,
    partial: Vec<f64>,
}

impl ViscousDamping {
    /// Viscous damping at `ratio` of critical.
    pub fn new(ratio: f64) -> Self {
        ViscousDamping {
            ratio,
            partial: Vec::new(),
        }
    }
}

impl Effect<DemState> for ViscousDamping {
    fn name(&self) -> &'static str {
        "ViscousDamping"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::PostForce)
    }
    fn apply(&mut self, _stage: Stage, s: &mut DemState, dt: f64) {
        let c = 2.0 * self.ratio * s.omega_ref;
        let p = &mut s.particles;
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
        s.damped += (e + er) * dt;
    }
}

/// Uniform gravity.
#[derive(Debug, Clone, Copy, Default)]
pub struct Gravity {
    /// Acceleration (m/s²).
    pub g: Vec3,
}

impl Effect<DemState> for Gravity {
    fn name(&self) -> &'static str {
        "Gravity"
    }
    fn stages(&self) -> StageMask {
        StageMask::of(Stage::Force)
    }
    fn apply(&mut self, _stage: Stage, s: &mut DemState, _dt: f64) {
        let g = self.g;
        let p = &mut s.particles;
        let mass = &p.mass;
        p.force
            .par_iter_mut()
            .zip(mass.par_iter())
            .for_each(|(f, m)| *f += g * *m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use saxum_core::rng::unit;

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
            omega_ref: 1.0,
        };
        let mut b = a.clone();
        let (h, dt) = (0.5e-7, 1e-7);
        let mut d = LocalDamping::new(0.4, form);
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
        LocalDamping::new(0.4, form).damp_kick(&mut b, &inv_m, &inv_i, h, dt);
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
            omega_ref: 1.0,
        };
        for (form, want) in [
            (DampingForm::StepVelocity, f + 0.4 * f.abs()),
            (DampingForm::MidStep, f - 0.4 * f.abs()),
        ] {
            let mut s = st.clone();
            LocalDamping::new(0.4, form).apply(Stage::PostForce, &mut s, dt);
            let got = s.particles.force[0].x;
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "{form:?}: {got} vs {want}"
            );
        }
    }
}
