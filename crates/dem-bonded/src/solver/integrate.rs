//! Kick–drift–kick integration: the half kicks `v += F/m·dt/2`, `ω += T/I·dt/2` and the drift
//! `x += v·dt` run as flat vector loops over the components, in parallel, with `1/m`, `1/I`
//! cached per component (0 for prescribed particles, so the kicks leave them alone). The drift
//! also writes the kernel records ([`crate::bonds::Rec`]). Without grips the first half kick,
//! the drift and the records are one pass per chunk of particles (the same operations per
//! component, so the same result bit for bit). Cundall local damping, when on, replaces the
//! second half kick with its fused damping and kick ([`crate::effects::LocalDamping`]).
//! Each chunk's loops run on the SIMD path selected at run time ([`simd::run`]).

use super::DemSolver;
use crate::bonds::{fill_records, record, Rec};
use crate::effects::inverse_per_component;
use crate::{drift_seq, flat, flat_mut, kick_seq};
use rayon::prelude::*;
use saxum_core::{simd, Boundary, Vec3};

impl DemSolver {
    /// Recomputes `1/m`, `1/I` (zero for prescribed particles) when the particles changed.
    pub(super) fn refresh_inverse(&mut self) {
        if !self.inv_stale {
            return;
        }
        let p = &self.state.particles;
        inverse_per_component(&p.mass, &p.flags, &mut self.inv_m);
        if p.has_rotation() {
            inverse_per_component(&p.inertia, &p.flags, &mut self.inv_i);
        } else {
            self.inv_i.clear();
        }
        self.inv_stale = false;
    }

    /// First half kick `v += F/m·dt/2`, `ω += T/I·dt/2` (prescribed particles have
    /// `1/m = 1/I = 0`), the grip velocities (members get the grip velocity and no spin),
    /// then the drift `x += v·dt` and the kernel records: flat vector loops over the
    /// components.
    pub(super) fn first_kick_drift(&mut self, dt: f64, boundary: &Boundary) {
        self.refresh_inverse();
        let h = 0.5 * dt;
        let rot = self.state.particles.has_rotation();
        if boundary.grips.is_empty() {
            self.kick_drift_fused(h, dt);
            return;
        }
        {
            let p = &mut self.state.particles;
            flat_axpy(flat_mut(&mut p.vel), flat(&p.force), &self.inv_m, h);
            if rot {
                flat_axpy(flat_mut(&mut p.angvel), flat(&p.torque), &self.inv_i, h);
            }
        }
        let p = &mut self.state.particles;
        boundary.impose_grips(p);
        flat_drift(flat_mut(&mut p.pos), flat(&p.vel), dt);
        fill_records(&p.pos, &p.radius, &p.angvel, &mut self.rec);
        self.rec_stale = false;
    }

    /// [`Self::first_kick_drift`] without grips, in one pass per chunk of [`FUSED_CHUNK`] particles
    /// (kick, spin kick, drift and kernel records while the chunk is in cache): the same
    /// operations per component as the separate passes, so the same result bit for bit.
    fn kick_drift_fused(&mut self, h: f64, dt: f64) {
        let p = &mut self.state.particles;
        let c3 = 3 * FUSED_CHUNK;
        let rot = p.has_rotation();
        let n = p.pos.len();
        self.rec.resize(n, [0.0; 8]);
        let radius = &p.radius;
        let tasks = flat_mut(&mut p.vel)
            .par_chunks_mut(c3)
            .zip(flat(&p.force).par_chunks(c3))
            .zip(self.inv_m.par_chunks(c3))
            .zip(flat_mut(&mut p.pos).par_chunks_mut(c3))
            .zip(self.rec.par_chunks_mut(FUSED_CHUNK));
        if rot {
            tasks
                .zip(flat_mut(&mut p.angvel).par_chunks_mut(c3))
                .zip(flat(&p.torque).par_chunks(c3))
                .zip(self.inv_i.par_chunks(c3))
                .enumerate()
                .for_each(|(c, (((((((v, f), im), x), r), w), t), ii))| {
                    simd::run(
                        #[inline(always)]
                        || {
                            kick_seq(v, f, im, h);
                            kick_seq(w, t, ii, h);
                            drift_seq(x, v, dt);
                            fill_chunk(&radius[c * FUSED_CHUNK..], x, Some(w), r);
                        },
                    )
                });
        } else {
            tasks.enumerate().for_each(|(c, ((((v, f), im), x), r))| {
                simd::run(
                    #[inline(always)]
                    || {
                        kick_seq(v, f, im, h);
                        drift_seq(x, v, dt);
                        fill_chunk(&radius[c * FUSED_CHUNK..], x, None, r);
                    },
                )
            });
        }
        self.rec_stale = false;
    }

    /// Second half kick (velocities and spins).
    pub(super) fn second_kick(&mut self, h: f64) {
        self.refresh_inverse();
        let p = &mut self.state.particles;
        flat_axpy(flat_mut(&mut p.vel), flat(&p.force), &self.inv_m, h);
        if p.has_rotation() {
            flat_axpy(flat_mut(&mut p.angvel), flat(&p.torque), &self.inv_i, h);
        }
    }
}

/// The kernel records `rec` of one chunk of particles from their radii and their positions
/// `x` and spins `w` as flat components.
#[inline(always)]
fn fill_chunk(radius: &[f64], x: &[f64], w: Option<&[f64]>, rec: &mut [Rec]) {
    for (l, r) in rec.iter_mut().enumerate() {
        let q = 3 * l;
        let s = w.map(|w| Vec3::new(w[q], w[q + 1], w[q + 2]));
        let pos = Vec3::new(x[q], x[q + 1], x[q + 2]);
        *r = record(&pos, radius[l], s.as_ref());
    }
}

/// Flat components per rayon task.
const FLAT_LEN: usize = 3 * 2048;

/// Particles per task of the fused kick–drift pass.
const FUSED_CHUNK: usize = 1024;

/// `y += x·(h·w)` per component (a half kick with `w = 1/m`), in parallel.
fn flat_axpy(y: &mut [f64], x: &[f64], w: &[f64], h: f64) {
    y.par_chunks_mut(FLAT_LEN)
        .zip(x.par_chunks(FLAT_LEN))
        .zip(w.par_chunks(FLAT_LEN))
        .for_each(|((y, x), w)| {
            simd::run(
                #[inline(always)]
                || kick_seq(y, x, w, h),
            )
        });
}

/// `x += v·dt` per component, in parallel.
fn flat_drift(x: &mut [f64], v: &[f64], dt: f64) {
    x.par_chunks_mut(FLAT_LEN)
        .zip(v.par_chunks(FLAT_LEN))
        .for_each(|(x, v)| {
            simd::run(
                #[inline(always)]
                || drift_seq(x, v, dt),
            )
        });
}
