//! The force stage of a step ([`DemSolver::compute_forces`]): the kernel pass over the bonds
//! and contacts (pass 1 of the solver docs: one result row per interaction, no sums), the
//! crack events of the bonds that broke, the per-particle gather (pass 2: each particle's sum
//! in a fixed order), then the walls and grips, measured into the [`Boundary`].

use super::DemSolver;
use crate::bonds::{fill_records, Row};
use crate::incidence::Csr;
use crate::law::Kin;
use rayon::prelude::*;
use saxum_core::simd::{self, Path, Selected};
use saxum_core::{Boundary, Vec3};
use std::time::Instant;

/// Minimum number of particles per rayon task.
const MIN_LEN: usize = 512;

impl DemSolver {
    /// Evaluates every bond and contact (pass 1 of the force stage: per-interaction results
    /// into the blocked records, no sums; the gather is pass 2); returns the number of bonds
    /// that broke. Public for benchmarks: calling it outside [`Solver::step`] advances the
    /// incremental shear state and overwrites the records.
    ///
    /// [`Solver::step`]: saxum_core::Solver::step
    pub fn kernel_pass(&mut self, dt: f64) -> u32 {
        if self.state.particles.has_rotation() {
            self.kernel::<true>(dt)
        } else {
            self.kernel::<false>(dt)
        }
    }

    fn kernel<const ROT: bool>(&mut self, dt: f64) -> u32 {
        let p = &self.state.particles;
        if self.rec_stale {
            fill_records(&p.pos, &p.radius, &p.angvel, &mut self.rec);
            self.rec_stale = false;
        }
        let kin = Kin {
            pos: &p.pos,
            vel: &p.vel,
            angvel: &p.angvel,
            radius: &p.radius,
            rec: &self.rec,
        };
        let law = self.law;
        // Bonds: independent blocks, results per bond (no sums), so the split is free.
        let broke = self.bonds.eval::<ROT>(&kin, &law, dt);
        // Contacts: the same kernel (they follow the law of broken bonds); never break.
        self.conts.eval::<ROT>(&kin, &law, dt);
        broke
    }

    /// The whole force stage for the current positions and velocities, as in a step: bonds and
    /// contacts, crack events, per-particle gather, walls and grips (measured into
    /// `boundary`). Effects are not applied. Public for verification tests.
    pub fn compute_forces(&mut self, dt: f64, boundary: &mut Boundary) {
        let t0 = Instant::now();
        let broke = self.kernel_pass(dt);
        if broke > 0 {
            self.record_cracks(dt);
        }
        let t1 = Instant::now();
        self.timers.add("bonds+contacts", t1 - t0);
        if self.state.particles.has_rotation() {
            self.gather::<true>();
        } else {
            self.gather::<false>();
        }
        let t2 = Instant::now();
        self.timers.add("gather", t2 - t1);
        boundary.clear_measurements();
        if boundary.walls.iter().any(|w| w.active) {
            self.refresh_wall_candidates(boundary);
            if self.state.particles.has_rotation() {
                self.walls::<true>(boundary, dt);
            } else {
                self.walls::<false>(boundary, dt);
            }
        } else {
            self.wall_energy = 0.0;
        }
        boundary.measure_grips(&self.state.particles);
        self.timers.add("walls+grips", t2.elapsed());
    }

    /// Pass 2 of the force stage: the force and torque of each particle, summed from its
    /// bonds (as `a`, then as `b`), then its contacts likewise, in a fixed order per particle
    /// ([`Csr::add`](crate::incidence::Csr::add)), on the SIMD path selected at run time.
    fn gather<const ROT: bool>(&mut self) {
        match simd::select() {
            Selected::Baseline(p) => self.gather_on::<ROT, _>(p),
            Selected::Avx2(p) => self.gather_on::<ROT, _>(p),
            Selected::Avx512(p) => self.gather_on::<ROT, _>(p),
        }
    }

    /// [`Self::gather`] on path `P`: each chunk of particles is one plain loop (no call per
    /// particle) in a function compiled with the path's target features.
    fn gather_on<const ROT: bool, P: Path>(&mut self, path: P) {
        let p = &mut self.state.particles;
        let (bc, cc) = (&self.bond_csr, &self.cont_csr);
        let (bo, co) = (self.bonds.rows(), self.conts.rows());
        let (bonds, conts) = ((bc, bo), (cc, co));
        if ROT {
            p.force
                .par_chunks_mut(MIN_LEN)
                .zip(p.torque.par_chunks_mut(MIN_LEN))
                .enumerate()
                .for_each(|(c, (f, t))| {
                    path.vectorize(
                        #[inline(always)]
                        || {
                            for (j, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                                (*f, *t) =
                                    particle_sum::<ROT, P>(path, bonds, conts, c * MIN_LEN + j);
                            }
                        },
                    )
                });
        } else {
            p.force
                .par_chunks_mut(MIN_LEN)
                .enumerate()
                .for_each(|(c, f)| {
                    path.vectorize(
                        #[inline(always)]
                        || {
                            for (j, f) in f.iter_mut().enumerate() {
                                *f = particle_sum::<ROT, P>(path, bonds, conts, c * MIN_LEN + j).0;
                            }
                        },
                    )
                });
        }
    }
}

/// Particle `i`'s force and torque from its bonds `(lists, rows)`, then its contacts.
#[inline(always)]
fn particle_sum<const ROT: bool, P: Path>(
    path: P,
    (bc, bo): (&Csr, &[Row]),
    (cc, co): (&Csr, &[Row]),
    i: usize,
) -> (Vec3, Vec3) {
    let (mut f, mut t) = ([0.0; 4], [0.0; 4]);
    bc.add::<ROT, P>(path, i, bo, &mut f, &mut t);
    cc.add::<ROT, P>(path, i, co, &mut f, &mut t);
    (Vec3::new(f[0], f[1], f[2]), Vec3::new(t[0], t[1], t[2]))
}
