//! The bonded-particle DEM solver (Scholtès & Donzé 2013 / Yade JCFpm; REFERENCE §1).
//!
//! ## Data layout and parallel force computation
//! Particles are spatially sorted (Morton order, [`ParticleSet::spatial_sort`]) at setup.
//! The bonds created at setup (`0..bonds_initial`, kept for the whole run, intact or broken)
//! and the new frictional contacts found by the Verlet list are each stored in blocks of 16
//! lanes (8 with AVX-512; [`crate::bonds`]), sorted by their first sphere `a`; `k_n`,
//! `t·A_int` and `c·A_int` are precomputed per interaction ([`Par`]). The force stage has two
//! passes, both parallel (rayon, no shared writes):
//!
//! 1. every block of bonds, then of contacts, is evaluated lane-parallel; each interaction
//!    writes its own result row (force on `a`, lever arms, `n × F_s`), no sums. The kernel
//!    reads each sphere's position, radius and spin from one packed 64-byte record
//!    ([`crate::bonds::Rec`]), written by the drift;
//! 2. for each particle `i`, its force and torque are summed from its bonds as `a`
//!    (contiguous rows), its bonds as `b` (CSR list), then its contacts likewise, each in
//!    ascending interaction order ([`crate::incidence`]).
//!
//! The kicks, the drift and Cundall damping run as flat vector loops over the components,
//! with `1/m`, `1/I` cached per component (0 for prescribed particles).
//!
//! Every per-particle sum thus has a fixed order whatever the partition of the work among
//! threads. No float atomics, no reduction whose order depends on the thread count: the
//! result is bit-for-bit the same with any number of threads.
//!
//! ## Double-counting rule for broken bonds
//! A bond record is never removed: after breaking it stays in the bond range as a frictional,
//! compression-only interaction (erased and created anew as a contact as in [`crate::law`]). The new-contact
//! list (a [`VerletList`] with `Cutoff::RadiusSum(1.0)` and a skin) therefore **excludes every
//! pair that has a bond record**, intact or broken, so no pair is ever counted twice. Contact
//! shear forces survive a list rebuild by merging the old and new sorted pair lists.
//!
//! ## Walls (sphere–plane)
//! The normal stiffness of a sphere–wall contact is Yade's for box and wall contacts
//! (`Ig2_Box_Sphere_ScGeom` and `Ig2_Wall_Sphere_ScGeom` give both radii of the geometry as the
//! sphere radius R, so eq. 3 with a platen of the rock's modulus gives `k_n = Y·R`).
//! Normal force `k_n·δ` with the overlap δ; frictionless unless `wall.friction > 0`, then an
//! incremental tangential force (`k_s = P·k_n`) with Coulomb slip `|F_s| ≤ μ·F_n`, kept per
//! particle–wall pair and dropped when the contact opens. The lever arm is `R − δ/2` (midpoint
//! of the overlap, as for sphere pairs). Wall contacts are evaluated in a sequential loop
//! (walls outer, particles inner, ascending) so the wall measurements have a fixed summation
//! order. Only candidate particles are visited: those within 1.5 Verlet skins of the wall
//! plane, listed whenever the neighbour list is rebuilt, the wall set changes or a wall has
//! moved more than half a skin since the listing (a particle moves at most one skin and the
//! wall half a skin before the list is renewed, so no touching particle is missed). A
//! particle that leaves the list has its wall shear force reset, as for an opened contact.
//!
//! ## Time step
//! [`Solver::stable_dt`] is Yade's P-wave estimate `s·R_min·sqrt(ρ/Y)` (s =
//! `timestep_safety`), capped by a stiffness check ([`DemSolver::stiffness_dt`]): a
//! Gershgorin bound on the largest eigenvalue of the mass-normalised stiffness of the summed
//! bond and contact springs of each particle, including the spin rows when rotation is on.
//! With bonds longer than touching (γ_int ≈ 1.3–1.6) and small spheres bonded to large ones,
//! the lever arms make the spin modes stiffer than the translational ones, and the P-wave step
//! alone at s = 0.5 was measured unstable here (a smoke UCS lost 99% of its bonds at 0.2%
//! strain, and its result depended on s); the cap removes that.
//!
//! ## Love–Weber stress
//! `σ_i = (1/V_i)·Σ_c l_c ⊗ f_c` (tension positive), `l_c` the branch vector from the centre to
//! the contact point, `f_c` the force on i; the symmetric part is returned. `V_i` is the
//! sphere volume divided by `(1 − porosity)` (each particle owns its share of the voids), the
//! porosity being `1 − ΣV_sphere/V_box` of the specimen bounding box at setup. Contacts with
//! the rigid walls of the last step are included (branch −n_w·(R − δ/2), the wall force on
//! the particle), so the volume average of the particle stresses balances the platen loads.

use crate::bonds::{fill_records, record, Bonds, Rec};
use crate::effects::{DemState, Gravity, LocalDamping, Rotation, ViscousDamping};
use crate::incidence::Csr;
use crate::law::{strain_energy, Inter, Kin, Law, Par, CONTACT, INTACT, JUST_TENSILE, OPEN};
use crate::setup::detect_bonds;
use crate::DemError;
use crate::{drift_seq, flat, flat_mut, kick_seq};
use rayon::prelude::*;
use saxum_core::integrate::pwave_dt;
use saxum_core::neighbor::{Cutoff, VerletList};
use saxum_core::scene::{DemConfig, EffectConfig, Validator};
use saxum_core::solver::Link;
use saxum_core::specimen::Specimen;
use saxum_core::{
    Boundary, CrackEvent, CrackMode, Effect, EffectSet, Energies, Mat3, Needs, ParticleSet, Solver,
    SolverStats, Stage, StageTimers, Vec3,
};
use std::time::Instant;

/// Minimum number of particles per rayon task.
const MIN_LEN: usize = 512;

use crate::effects::inverse_per_component;

/// The bonded-particle DEM solver.
pub struct DemSolver {
    state: DemState,
    effects: EffectSet<DemState>,
    /// Cundall local damping, applied fused with the second half kick (not in `effects`).
    local_damping: Option<LocalDamping>,
    /// The effects in scene order.
    effect_names: Vec<&'static str>,
    law: Law,
    density: f64,
    safety: f64,
    seed: u64,
    /// The bonds (fixed at setup, sorted by `a`), blocked structure of arrays.
    bonds: Bonds,
    /// The new frictional contacts (sorted by `a`, then `b`), blocked like the bonds (rebuilt
    /// with the Verlet list).
    conts: Bonds,
    intact: usize,
    /// The bonds of each particle (as `a`, then as `b`) for the gather (fixed at setup).
    bond_csr: Csr,
    /// The contacts of each particle, likewise (rebuilt with the contact list).
    cont_csr: Csr,
    bond_start: Vec<u32>,
    bond_nbr: Vec<u32>,
    verlet: VerletList,
    cracks: Vec<CrackEvent>,
    time: f64,
    steps: u64,
    timers: StageTimers,
    gamma: f64,
    coordination: f64,
    porosity: f64,
    wall_fs: Vec<Vec<Vec3>>,
    /// Candidate particles of each wall (ascending) and the wall position when listed.
    wall_cand: Vec<Vec<u32>>,
    /// The walls of the last step (geometry, for the Love–Weber stress of wall contacts).
    last_walls: Vec<saxum_core::Wall>,
    wall_ref: Vec<(usize, f64, f64)>,
    wall_stale: bool,
    skin: f64,
    wall_energy: f64,
    friction_work: f64,
    /// Contact-list rebuilds so far (the stable step is recomputed after each).
    rebuilds: u64,
    /// Cached stable step: (value, step it was computed at, rebuilds then).
    dt_cache: std::cell::Cell<Option<(f64, u64, u64)>>,
    /// `1/m` and `1/I` per particle component (each repeated three times, so the kicks are
    /// flat vector loops), 0 for prescribed particles; recomputed after `particles_mut`.
    inv_m: Vec<f64>,
    inv_i: Vec<f64>,
    inv_stale: bool,
    /// Kernel records (position, radius, spin) of the current state, written by the drift;
    /// rebuilt before the kernel when stale (after `particles_mut` or pre-force effects).
    rec: Vec<Rec>,
    rec_stale: bool,
}

/// The stable time step is recomputed at least every this many steps (and after every
/// contact-list rebuild): it changes only as bonds break and contacts close, and its
/// O(interactions) evaluation would otherwise cost about half a force pass per step.
pub const DT_REFRESH_STEPS: u64 = 32;

impl DemSolver {
    /// Builds the solver: particles of `density` (kg/m³) from the specimen, spatially sorted,
    /// bonds by `cfg.interaction`, effects from the scene list (GPD-only effects are rejected).
    /// `seed` is kept for reproducibility records; the bonded law itself draws nothing.
    pub fn new(
        specimen: &Specimen,
        density: f64,
        cfg: &DemConfig,
        effects: &[EffectConfig],
        seed: u64,
    ) -> Result<DemSolver, DemError> {
        let n = specimen.centers.len();
        if n == 0 {
            return Err(DemError::EmptySpecimen);
        }
        if specimen.radii.len() != n {
            return Err(DemError::LengthMismatch {
                centers: n,
                radii: specimen.radii.len(),
            });
        }
        for (id, (&r, c)) in specimen.radii.iter().zip(&specimen.centers).enumerate() {
            if !(r.is_finite() && r > 0.0) {
                return Err(DemError::BadRadius { id, radius: r });
            }
            if !c.iter().all(|x| x.is_finite()) {
                return Err(DemError::BadCenter { id });
            }
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(DemError::BadDensity(density));
        }
        let mut v = Validator::default();
        cfg.validate(&mut v, "dem");
        if let Some((field, message)) = v.errors.into_iter().next() {
            return Err(DemError::Config { field, message });
        }
        let (effect_set, local_damping) = build_effects(effects)?;
        let effect_names: Vec<&'static str> = effects.iter().map(|e| e.name()).collect();

        let mut p = ParticleSet::from_spheres(&specimen.centers, &specimen.radii, density);
        if effect_set.needs().contains(Needs::ROTATION) {
            p.enable_rotation();
        }
        let rmean = specimen.radii.iter().sum::<f64>() / n as f64;
        p.spatial_sort(2.0 * rmean);

        let bonds = detect_bonds(&p.pos, &p.radius, cfg.interaction)?;
        let law_tan_phi = cfg.friction_deg.to_radians().tan();
        let inters: Vec<Inter> = bonds
            .pairs
            .iter()
            .map(|&(a, b)| {
                let d = p.pos[b as usize] - p.pos[a as usize];
                // As the kernel computes it, so that the initial state is stress-free exactly.
                let dist = crate::law::distance([d.x, d.y, d.z]);
                Inter {
                    a,
                    b,
                    d_eq: dist,
                    fs: Vec3::zeros(),
                    nrm: d / dist,
                    state: INTACT,
                    tan: law_tan_phi,
                }
            })
            .collect();
        let nbonds = inters.len();
        // The bonds of each particle for the gather (fixed at setup).
        let bond_csr = Csr::of(n, bonds.pairs.iter().copied());
        // Sorted bonded partners of each particle (both directions).
        let mut cnt = vec![0u32; n + 1];
        for &(a, b) in &bonds.pairs {
            cnt[a as usize + 1] += 1;
            cnt[b as usize + 1] += 1;
        }
        for i in 0..n {
            cnt[i + 1] += cnt[i];
        }
        let mut fill = cnt.clone();
        let mut bond_nbr = vec![0u32; 2 * nbonds];
        for &(a, b) in &bonds.pairs {
            bond_nbr[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            bond_nbr[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        for i in 0..n {
            bond_nbr[cnt[i] as usize..cnt[i + 1] as usize].sort_unstable();
        }

        // Porosity of the specimen box.
        let vs: f64 = p
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum();
        let ext = specimen.bbox_max - specimen.bbox_min;
        let (lo, hi) = p.bounds();
        let vbox = if ext.iter().all(|x| x.is_finite() && *x > 0.0) {
            ext.x * ext.y * ext.z
        } else {
            let e = hi - lo;
            e.x * e.y * e.z
        };
        let porosity = (1.0 - vs / vbox).clamp(0.0, 0.95);
        let lmax = (hi - lo).amax();
        let omega_ref = std::f64::consts::PI * (cfg.young / density).sqrt() / lmax;

        let rmin = specimen.rmin();
        let law = Law {
            young: cfg.young,
            ratio: cfg.stiffness_ratio,
            tensile: cfg.tensile_strength,
            cohesion: cfg.cohesion,
            tan_phi: law_tan_phi,
            tan_res: cfg.residual_friction().to_radians().tan(),
            shear: cfg.shear_increment,
        };
        let par: Vec<Par> = inters
            .iter()
            .map(|it| law.par(p.radius[it.a as usize], p.radius[it.b as usize]))
            .collect();
        let mut s = DemSolver {
            state: DemState {
                particles: p,
                damped: 0.0,
                omega_ref,
            },
            effects: effect_set,
            local_damping,
            effect_names,
            law,
            density,
            safety: cfg.timestep_safety,
            seed,
            bonds: Bonds::new(&inters, &par, n),
            conts: Bonds::empty(n),
            intact: nbonds,
            bond_csr,
            cont_csr: Csr::of(n, std::iter::empty()),
            bond_start: cnt,
            bond_nbr,
            verlet: VerletList::new(Cutoff::RadiusSum(1.0), cfg.skin * rmin, true),
            cracks: Vec::new(),
            time: 0.0,
            steps: 0,
            timers: StageTimers::default(),
            gamma: bonds.gamma,
            coordination: bonds.coordination,
            porosity,
            wall_fs: Vec::new(),
            wall_cand: Vec::new(),
            last_walls: Vec::new(),
            wall_ref: Vec::new(),
            wall_stale: true,
            skin: cfg.skin * rmin,
            wall_energy: 0.0,
            friction_work: 0.0,
            rebuilds: 0,
            dt_cache: std::cell::Cell::new(None),
            inv_m: Vec::new(),
            inv_i: Vec::new(),
            inv_stale: true,
            rec: Vec::new(),
            rec_stale: true,
        };
        s.update_contacts(true);
        Ok(s)
    }

    /// Interaction range γ_int used for the bonds.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Mean coordination reached at setup, 2·bonds/particles.
    pub fn coordination(&self) -> f64 {
        self.coordination
    }

    /// Porosity of the specimen box used for the Love–Weber volumes.
    pub fn porosity(&self) -> f64 {
        self.porosity
    }

    /// The seed the solver was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Density of the spheres (kg/m³).
    pub fn density(&self) -> f64 {
        self.density
    }

    /// Reference angular frequency of the lowest mode used by viscous damping (rad/s).
    pub fn omega_ref(&self) -> f64 {
        self.state.omega_ref
    }

    /// Number of bonds created at setup (`interactions()[..bonds_initial()]` are the bonds).
    pub fn bonds_initial(&self) -> usize {
        self.bonds.len()
    }

    /// Number of bonds still intact.
    pub fn bonds_intact(&self) -> usize {
        self.intact
    }

    /// All interactions as records: the bonds first, then the new contacts (a copy; the
    /// solver keeps the bonds in blocks, see [`crate::bonds`]).
    pub fn interactions(&self) -> Vec<Inter> {
        let mut v: Vec<Inter> = (0..self.bonds.len()).map(|k| self.bonds.get(k)).collect();
        v.extend((0..self.conts.len()).map(|k| self.conts.get(k)));
        v
    }

    /// Number of interactions (bonds and new contacts).
    pub fn interaction_count(&self) -> usize {
        self.bonds.len() + self.conts.len()
    }

    /// Interaction `k` (bonds first, then contacts) and its force on `a` in the last
    /// evaluation.
    fn inter_force(&self, k: usize) -> (Inter, Vec3) {
        if k < self.bonds.len() {
            (self.bonds.get(k), self.bonds.force(k))
        } else {
            let c = k - self.bonds.len();
            (self.conts.get(c), self.conts.force(c))
        }
    }

    /// Calls `g(a, b, state, force on a)` for every interaction, bonds first.
    fn for_each_inter(&self, mut g: impl FnMut(usize, usize, u8, Vec3)) {
        for k in 0..self.bonds.len() {
            let (a, b) = self.bonds.pair(k);
            g(a, b, self.bonds.state(k), self.bonds.force(k));
        }
        for k in 0..self.conts.len() {
            let (a, b) = self.conts.pair(k);
            g(a, b, self.conts.state(k), self.conts.force(k));
        }
    }

    /// The micro-parameters of the law.
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// Normal force of interaction `k` in the last evaluation (N, compression positive).
    pub fn normal_force(&self, k: usize) -> f64 {
        let (it, f) = self.inter_force(k);
        let p = &self.state.particles;
        let d = p.pos[it.b as usize] - p.pos[it.a as usize];
        -f.dot(&(d / d.norm()))
    }

    /// Lever arms `(l_a, l_b)` of the pair `(a, b)` at the current positions.
    fn levers(&self, a: usize, b: usize) -> (f64, f64) {
        let p = &self.state.particles;
        let d = (p.pos[b] - p.pos[a]).norm();
        let la = 0.5 * (d + p.radius[a] - p.radius[b]);
        (la, d - la)
    }

    /// Shear force on the first sphere of interaction `k` (N).
    pub fn shear_force(&self, k: usize) -> Vec3 {
        self.inter_force(k).0.fs
    }

    /// Energy dissipated by Coulomb slip is not tracked per contact; this returns the energy
    /// dissipated by wall friction so far (J).
    pub fn wall_friction_work(&self) -> f64 {
        self.friction_work
    }

    /// Evaluates every bond and contact (pass 1 of the force stage: per-interaction results
    /// into the blocked records, no sums; the gather is pass 2); returns the number of bonds
    /// that broke. Public for benchmarks: calling it outside [`Solver::step`] advances the
    /// incremental shear state and overwrites the records.
    pub fn kernel_pass(&mut self, dt: f64) -> u32 {
        if self.state.particles.has_rotation() {
            self.kernel::<true>(dt)
        } else {
            self.kernel::<false>(dt)
        }
    }

    /// Updates the new-contact list (rebuilt only past half the Verlet skin), as the step does
    /// before the force stage. Public for verification tests that move particles by hand.
    pub fn update_neighbours(&mut self) {
        self.update_contacts(false);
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
        self.measure_grips(boundary);
        self.timers.add("walls+grips", t2.elapsed());
    }

    fn record_cracks(&mut self, dt: f64) {
        let p = &self.state.particles;
        for k in 0..self.bonds.len() {
            let mode = match self.bonds.settle(k) {
                Some(JUST_TENSILE) => CrackMode::Tensile,
                Some(_) => CrackMode::Shear,
                None => continue,
            };
            self.intact -= 1;
            let (a, b) = self.bonds.pair(k);
            let d = p.pos[b] - p.pos[a];
            let dist = d.norm();
            let n = d / dist;
            let la = 0.5 * (dist + p.radius[a] - p.radius[b]);
            let c = p.pos[a] + n * la;
            self.cracks.push(CrackEvent {
                step: self.steps + 1,
                time: self.time + dt,
                pos: [c.x, c.y, c.z],
                mode,
                normal: [n.x, n.y, n.z],
                area: Law::area(p.radius[a], p.radius[b]),
                ids: [p.id[a], p.id[b]],
            });
        }
    }

    /// Pass 2 of the force stage: the force and torque of each particle, summed from its
    /// bonds (as `a`, then as `b`), then its contacts likewise, in a fixed order per particle
    /// ([`Csr::add`]).
    fn gather<const ROT: bool>(&mut self) {
        let p = &mut self.state.particles;
        let (bc, cc) = (&self.bond_csr, &self.cont_csr);
        let (bo, co) = (self.bonds.rows(), self.conts.rows());
        let sum = |i: usize| {
            let (mut f, mut t) = ([0.0; 4], [0.0; 4]);
            bc.add::<ROT>(i, bo, &mut f, &mut t);
            cc.add::<ROT>(i, co, &mut f, &mut t);
            (Vec3::new(f[0], f[1], f[2]), Vec3::new(t[0], t[1], t[2]))
        };
        // Chunks of particles, each a plain loop (no call per particle).
        if ROT {
            p.force
                .par_chunks_mut(MIN_LEN)
                .zip(p.torque.par_chunks_mut(MIN_LEN))
                .enumerate()
                .for_each(|(c, (f, t))| {
                    for (j, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                        (*f, *t) = sum(c * MIN_LEN + j);
                    }
                });
        } else {
            p.force
                .par_chunks_mut(MIN_LEN)
                .enumerate()
                .for_each(|(c, f)| {
                    for (j, f) in f.iter_mut().enumerate() {
                        *f = sum(c * MIN_LEN + j).0;
                    }
                });
        }
    }

    fn walls<const ROT: bool>(&mut self, boundary: &mut Boundary, dt: f64) {
        let p = &mut self.state.particles;
        let n = p.len();
        let law = self.law;
        if self.wall_fs.len() < boundary.walls.len() {
            self.wall_fs.resize(boundary.walls.len(), Vec::new());
        }
        let mut energy = 0.0;
        let cands = &self.wall_cand;
        for (wi, w) in boundary.walls.iter_mut().enumerate() {
            if !w.active {
                continue;
            }
            let nw = w.normal();
            let fric = w.friction > 0.0;
            let fsv = &mut self.wall_fs[wi];
            if fric && fsv.len() != n {
                fsv.clear();
                fsv.resize(n, Vec3::zeros());
            }
            let (mut wf, mut wk, mut wc, mut wkd) = (Vec3::zeros(), 0.0, 0usize, 0.0);
            for &i in &cands[wi] {
                let i = i as usize;
                let r = p.radius[i];
                let delta = w.overlap(&p.pos[i], r);
                if delta <= 0.0 {
                    if fric {
                        fsv[i] = Vec3::zeros();
                    }
                    continue;
                }
                // Yade's box and wall contacts: k_n = Y·R (see the module docs).
                let kn = law.young * r;
                let fnw = kn * delta;
                let mut f = nw * fnw;
                energy += fnw * delta * 0.5;
                if fric {
                    let ks = law.ratio * kn;
                    let l = r - 0.5 * delta;
                    let mut vc = p.vel[i];
                    if ROT {
                        vc += p.angvel[i].cross(&(-nw * l));
                    }
                    let vt = vc - nw * vc.dot(&nw);
                    let mut fs = fsv[i] - vt * (ks * dt);
                    fs -= nw * fs.dot(&nw);
                    let lim = w.friction * fnw;
                    let s = fs.norm();
                    if s > lim {
                        let slipped = fs * (1.0 - lim / s);
                        self.friction_work += slipped.norm() * vt.norm() * dt;
                        fs *= lim / s;
                    }
                    fsv[i] = fs;
                    energy += fs.norm_squared() / (2.0 * ks);
                    f += fs;
                    if ROT {
                        p.torque[i] += (-nw * l).cross(&fs);
                    }
                }
                p.force[i] += f;
                wf -= f;
                wk += kn;
                wkd += kn * delta;
                wc += 1;
            }
            w.force = wf;
            w.stiffness = wk;
            w.contacts = wc;
            // Σ k·δ / Σ k: the wall contacts are numerical springs, not rock (see Wall docs).
            w.penetration = if wk > 0.0 { wkd / wk } else { 0.0 };
        }
        self.wall_energy = energy;
        // Kept for the Love–Weber stress of particles touching a wall (clone_from reuses the
        // allocation: no allocation per step once the wall set is known).
        self.last_walls.clone_from(&boundary.walls);
    }

    /// Lists the candidate particles of every wall when the neighbour list was rebuilt, the
    /// wall set changed or a wall moved more than half a skin (see the module docs).
    fn refresh_wall_candidates(&mut self, boundary: &Boundary) {
        let half = 0.5 * self.skin;
        let same = self.wall_ref.len() == boundary.walls.len()
            && boundary
                .walls
                .iter()
                .zip(&self.wall_ref)
                .all(|(w, &(axis, sign, pos))| {
                    w.axis == axis && w.sign() == sign && (w.pos - pos).abs() <= half
                });
        if same && !self.wall_stale {
            return;
        }
        let p = &self.state.particles;
        let n = p.len();
        let margin = 1.5 * self.skin;
        self.wall_ref.clear();
        self.wall_ref
            .extend(boundary.walls.iter().map(|w| (w.axis, w.sign(), w.pos)));
        self.wall_cand.resize(boundary.walls.len(), Vec::new());
        for (wi, w) in boundary.walls.iter().enumerate() {
            let c = &mut self.wall_cand[wi];
            c.clear();
            c.extend(
                (0..n as u32)
                    .filter(|&i| w.overlap(&p.pos[i as usize], p.radius[i as usize]) > -margin),
            );
            // A particle leaving the list has no contact: its shear history is dropped.
            if let Some(fsv) = self.wall_fs.get_mut(wi) {
                if fsv.len() == n {
                    let mut j = 0;
                    for (i, fs) in fsv.iter_mut().enumerate() {
                        if j < c.len() && c[j] as usize == i {
                            j += 1;
                        } else {
                            *fs = Vec3::zeros();
                        }
                    }
                }
            }
        }
        self.wall_stale = false;
    }

    /// Sums the force on the members of every grip (ascending particle order), one pass.
    fn measure_grips(&mut self, boundary: &mut Boundary) {
        if boundary.grips.is_empty() {
            return;
        }
        let p = &self.state.particles;
        let gmask = boundary.grips.iter().fold(0u8, |m, g| m | g.flag);
        for g in boundary.grips.iter_mut() {
            g.force = Vec3::zeros();
        }
        for (i, &fl) in p.flags.iter().enumerate() {
            if fl & gmask != 0 {
                for g in boundary.grips.iter_mut() {
                    if fl & g.flag != 0 {
                        g.force += p.force[i];
                    }
                }
            }
        }
    }

    /// Recomputes `1/m`, `1/I` (zero for prescribed particles) when the particles changed.
    fn refresh_inverse(&mut self) {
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
    fn kick_drift(&mut self, dt: f64, boundary: &Boundary) {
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
        let grips = &boundary.grips[..];
        let gmask = grips.iter().fold(0u8, |m, g| m | g.flag);
        let p = &mut self.state.particles;
        if gmask != 0 {
            for i in 0..p.len() {
                if p.flags[i] & gmask != 0 {
                    for g in grips {
                        if p.flags[i] & g.flag != 0 {
                            p.vel[i] = g.vel;
                        }
                    }
                    if rot {
                        p.angvel[i] = Vec3::zeros();
                    }
                }
            }
        }
        flat_drift(flat_mut(&mut p.pos), flat(&p.vel), dt);
        fill_records(&p.pos, &p.radius, &p.angvel, &mut self.rec);
        self.rec_stale = false;
    }

    /// [`Self::kick_drift`] without grips, in one pass per chunk of [`FUSED_CHUNK`] particles
    /// (kick, spin kick, drift and kernel records while the chunk is in cache): the same
    /// operations per component as the separate passes, so the same result bit for bit.
    fn kick_drift_fused(&mut self, h: f64, dt: f64) {
        let p = &mut self.state.particles;
        let c3 = 3 * FUSED_CHUNK;
        let rot = p.has_rotation();
        let n = p.pos.len();
        self.rec.resize(n, [0.0; 8]);
        let radius = &p.radius;
        // The kernel records of one chunk (positions and spins as flat components).
        let fill = |c: usize, x: &[f64], w: Option<&[f64]>, rec: &mut [Rec]| {
            for (l, r) in rec.iter_mut().enumerate() {
                let q = 3 * l;
                let s = w.map(|w| Vec3::new(w[q], w[q + 1], w[q + 2]));
                let pos = Vec3::new(x[q], x[q + 1], x[q + 2]);
                *r = record(&pos, radius[c * FUSED_CHUNK + l], s.as_ref());
            }
        };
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
                    kick_seq(v, f, im, h);
                    kick_seq(w, t, ii, h);
                    drift_seq(x, v, dt);
                    fill(c, x, Some(w), r);
                });
        } else {
            tasks.enumerate().for_each(|(c, ((((v, f), im), x), r))| {
                kick_seq(v, f, im, h);
                drift_seq(x, v, dt);
                fill(c, x, None, r);
            });
        }
        self.rec_stale = false;
    }

    /// Second half kick (velocities and spins).
    fn kick(&mut self, h: f64) {
        self.refresh_inverse();
        let p = &mut self.state.particles;
        flat_axpy(flat_mut(&mut p.vel), flat(&p.force), &self.inv_m, h);
        if p.has_rotation() {
            flat_axpy(flat_mut(&mut p.angvel), flat(&p.torque), &self.inv_i, h);
        }
    }

    /// Updates the Verlet list and, when it was rebuilt (or `force`), the contact records and
    /// their per-particle lists. Allocation happens only here.
    fn update_contacts(&mut self, force: bool) {
        let p = &self.state.particles;
        let rebuilt = self.verlet.update(&p.pos, &p.radius);
        if !(rebuilt || force) {
            return;
        }
        self.rebuilds += 1;
        let old: Vec<Inter> = (0..self.conts.len()).map(|k| self.conts.get(k)).collect();
        let mut list: Vec<Inter> = Vec::with_capacity(old.len());
        let mut oi = 0usize;
        for i in 0..p.len() {
            let partners =
                &self.bond_nbr[self.bond_start[i] as usize..self.bond_start[i + 1] as usize];
            for &j in self.verlet.neighbours(i) {
                if partners.binary_search(&j).is_ok() {
                    continue; // pair has a bond record (intact or broken): never a contact too
                }
                let key = (i as u32, j);
                while oi < old.len() && (old[oi].a, old[oi].b) < key {
                    oi += 1;
                }
                if oi < old.len() && (old[oi].a, old[oi].b) == key {
                    list.push(old[oi]);
                } else {
                    // Created (D_eq set) at its first touching step (crate::law).
                    let d = p.pos[j as usize] - p.pos[i];
                    list.push(Inter {
                        a: i as u32,
                        b: j,
                        d_eq: OPEN,
                        fs: Vec3::zeros(),
                        nrm: d / d.norm(),
                        state: CONTACT,
                        tan: self.law.tan_res,
                    });
                }
            }
        }
        let law = self.law;
        let cpar: Vec<Par> = list
            .iter()
            .map(|it| law.par(p.radius[it.a as usize], p.radius[it.b as usize]))
            .collect();
        // The per-particle lists of the contacts (pushed in ascending `a`).
        let n = p.len();
        self.cont_csr = Csr::of(n, list.iter().map(|it| (it.a, it.b)));
        self.conts = Bonds::contacts(&list, &cpar, n);
        self.wall_stale = true;
    }

    /// The stiffness check of [`Solver::stable_dt`]: `2/sqrt(λ_G)`, where `λ_G` bounds the
    /// largest eigenvalue of the mass-normalised stiffness matrix of the intact bonds and
    /// compressed contacts by Gershgorin's theorem (row sums per particle; normal springs on
    /// the translational rows, shear springs coupling translations and, with rotation, spins
    /// through the lever arms). Kick–drift–kick is stable for `ω·dt < 2`, so this is a
    /// guaranteed-stable step of the linearised undamped system. It is never above the plain
    /// mass–spring limit `min sqrt(m_i/Σk_n)` by more than √2.
    pub fn stiffness_dt(&self) -> f64 {
        let p = &self.state.particles;
        let rot = p.has_rotation();
        let n = p.len();
        let mut lam_u = vec![0.0f64; n];
        let mut lam_w = vec![0.0f64; n];
        self.for_each_inter(|a, b, state, f| {
            if !(state == INTACT || f != Vec3::zeros()) {
                return;
            }
            let (ra, rb) = (p.radius[a], p.radius[b]);
            let kn = self.law.kn(ra, rb);
            let ks = self.law.ratio * kn;
            let (sa, sb) = (p.mass[a].sqrt().recip(), p.mass[b].sqrt().recip());
            let kt = kn.max(ks);
            lam_u[a] += kt * sa * (sa + sb);
            lam_u[b] += kt * sb * (sa + sb);
            if rot {
                let d = (p.pos[b] - p.pos[a]).norm();
                let la = 0.5 * (d + ra - rb);
                let lb = d - la;
                let (ga, gb) = (la / p.inertia[a].sqrt(), lb / p.inertia[b].sqrt());
                lam_u[a] += ks * sa * (ga + gb);
                lam_u[b] += ks * sb * (ga + gb);
                lam_w[a] += ks * ga * (sa + sb + ga + gb);
                lam_w[b] += ks * gb * (sa + sb + ga + gb);
            }
        });
        let lam = lam_u
            .iter()
            .chain(lam_w.iter())
            .cloned()
            .fold(0.0f64, f64::max);
        if lam > 0.0 {
            2.0 / lam.sqrt()
        } else {
            f64::INFINITY
        }
    }

    fn per_particle_volume(&self, r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r / (1.0 - self.porosity)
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
        .for_each(|((y, x), w)| kick_seq(y, x, w, h));
}

/// `x += v·dt` per component, in parallel.
fn flat_drift(x: &mut [f64], v: &[f64], dt: f64) {
    x.par_chunks_mut(FLAT_LEN)
        .zip(v.par_chunks(FLAT_LEN))
        .for_each(|(x, v)| drift_seq(x, v, dt));
}

/// The effect set of the scene list, with [`LocalDamping`] held apart (the solver applies it
/// fused with the second half kick).
fn build_effects(
    list: &[EffectConfig],
) -> Result<(EffectSet<DemState>, Option<LocalDamping>), DemError> {
    let mut v: Vec<Box<dyn Effect<DemState>>> = Vec::new();
    let mut local = None;
    for (k, e) in list.iter().enumerate() {
        if list[..k].iter().any(|o| o.name() == e.name()) {
            return Err(DemError::DuplicateEffect(e.name()));
        }
        match e {
            EffectConfig::Rotation => v.push(Box::new(Rotation)),
            EffectConfig::LocalDamping { lambda, form } => {
                if !(0.0..1.0).contains(lambda) {
                    return Err(DemError::Config {
                        field: format!("effects[{k}].lambda"),
                        message: format!("must be in [0, 1), got {lambda}"),
                    });
                }
                local = Some(LocalDamping::new(*lambda, *form))
            }
            EffectConfig::ViscousDamping { ratio } => {
                if !(ratio.is_finite() && *ratio >= 0.0) {
                    return Err(DemError::Config {
                        field: format!("effects[{k}].ratio"),
                        message: format!("must be >= 0, got {ratio}"),
                    });
                }
                v.push(Box::new(ViscousDamping::new(*ratio)))
            }
            EffectConfig::Gravity { g } => v.push(Box::new(Gravity {
                g: Vec3::new(g[0], g[1], g[2]),
            })),
            other => return Err(DemError::UnsupportedEffect(other.name())),
        }
    }
    Ok((EffectSet::new(v), local))
}

impl Solver for DemSolver {
    fn method(&self) -> &'static str {
        "dem"
    }

    fn particles(&self) -> &ParticleSet {
        &self.state.particles
    }

    fn particles_mut(&mut self) -> &mut ParticleSet {
        self.dt_cache.set(None);
        self.inv_stale = true;
        self.rec_stale = true;
        &mut self.state.particles
    }

    /// `min(P-wave step, stiffness step)`, cached for [`DT_REFRESH_STEPS`] steps or until the
    /// contact list is rebuilt or the particles are edited through `particles_mut`.
    fn stable_dt(&self) -> f64 {
        if let Some((dt, at, rb)) = self.dt_cache.get() {
            if rb == self.rebuilds && self.steps < at + DT_REFRESH_STEPS {
                return dt;
            }
        }
        let p = &self.state.particles;
        let pw = pwave_dt(&p.radius, self.density, self.law.young, self.safety);
        let dt = pw.min(self.stiffness_dt());
        self.dt_cache.set(Some((dt, self.steps, self.rebuilds)));
        dt
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    fn step(&mut self, dt: f64, boundary: &mut Boundary) {
        let t0 = Instant::now();
        self.kick_drift(dt, boundary);
        self.timers.add("integrate", t0.elapsed());
        if !self.effects.is_empty_at(Stage::PreForce) {
            self.effects.run(Stage::PreForce, &mut self.state, dt);
            self.rec_stale = true; // they may move or spin particles
        }
        let t1 = Instant::now();
        self.update_contacts(false);
        self.timers.add("neighbours", t1.elapsed());
        self.compute_forces(dt, boundary);
        let t2 = Instant::now();
        self.effects.run(Stage::Force, &mut self.state, dt);
        self.effects.run(Stage::PostForce, &mut self.state, dt);
        let t3 = Instant::now();
        self.timers.add("effects", t3 - t2);
        if self.local_damping.is_some() {
            // Damping and second half kick in one pass.
            self.refresh_inverse();
            let ld = self.local_damping.as_mut().expect("checked");
            ld.damp_kick(&mut self.state, &self.inv_m, &self.inv_i, 0.5 * dt, dt);
            self.timers.add("damping+kick", t3.elapsed());
        } else {
            self.kick(0.5 * dt);
            self.timers.add("integrate", t3.elapsed());
        }
        // The second half kick changed the velocities and spins the records hold (the next
        // drift rewrites them; a direct `compute_forces` must not read them stale).
        self.rec_stale = true;
        self.time += dt;
        self.steps += 1;
        self.effects.run(Stage::PostStep, &mut self.state, dt);
    }

    fn stress(&self, out: &mut Vec<Mat3>) {
        let p = &self.state.particles;
        out.clear();
        out.resize(p.len(), Mat3::zeros());
        self.for_each_inter(|a, b, _, f| {
            if f == Vec3::zeros() {
                return;
            }
            let (la, lb) = self.levers(a, b);
            let n = (p.pos[b] - p.pos[a]) / (la + lb);
            out[a] += (n * la) * f.transpose();
            out[b] += (n * lb) * f.transpose();
        });
        // Wall contacts: branch −n_w·(R − δ/2) to the contact point, force n_w·k_n·δ (+ the
        // tangential force of a frictional wall) on the particle.
        for (wi, w) in self.last_walls.iter().enumerate() {
            if !w.active {
                continue;
            }
            let nw = w.normal();
            for &i in self.wall_cand.get(wi).map(Vec::as_slice).unwrap_or(&[]) {
                let i = i as usize;
                let r = p.radius[i];
                let delta = w.overlap(&p.pos[i], r);
                if delta <= 0.0 {
                    continue;
                }
                let mut f = nw * (2.0 * self.law.young * r * delta);
                if let Some(fs) = self.wall_fs.get(wi).and_then(|v| v.get(i)) {
                    f += fs;
                }
                out[i] += (-nw * (r - 0.5 * delta)) * f.transpose();
            }
        }
        for (i, s) in out.iter_mut().enumerate() {
            let v = self.per_particle_volume(p.radius[i]);
            *s = 0.5 * (*s + s.transpose()) / v;
        }
    }

    fn damage(&self, out: &mut Vec<f64>) {
        let n = self.state.particles.len();
        let mut total = vec![0u32; n];
        let mut broken = vec![0u32; n];
        for k in 0..self.bonds.len() {
            let (a, b) = self.bonds.pair(k);
            let intact = self.bonds.state(k) == INTACT;
            for s in [a, b] {
                total[s] += 1;
                if !intact {
                    broken[s] += 1;
                }
            }
        }
        out.clear();
        out.extend(total.iter().zip(&broken).map(
            |(&t, &b)| {
                if t == 0 {
                    0.0
                } else {
                    b as f64 / t as f64
                }
            },
        ));
    }

    fn volumes(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.state
                .particles
                .radius
                .iter()
                .map(|&r| self.per_particle_volume(r)),
        );
    }

    fn cracks(&self) -> &[CrackEvent] {
        &self.cracks
    }

    fn links(&self, out: &mut Vec<Link>) {
        out.clear();
        out.extend((0..self.bonds.len()).map(|k| {
            let (a, b) = self.bonds.pair(k);
            Link {
                a: a as u32,
                b: b as u32,
                broken: self.bonds.state(k) != INTACT,
            }
        }));
    }

    fn energies(&self) -> Energies {
        let p = &self.state.particles;
        let mut strain = self.wall_energy;
        for k in 0..self.bonds.len() {
            strain += strain_energy(&self.bonds.get(k), &p.pos, &p.radius, &self.law);
        }
        for k in 0..self.conts.len() {
            strain += strain_energy(&self.conts.get(k), &p.pos, &p.radius, &self.law);
        }
        Energies {
            kinetic: p.kinetic_energy(),
            strain,
            damped: self.state.damped,
        }
    }

    fn stats(&self) -> SolverStats {
        let mut contacts = 0;
        self.for_each_inter(|_, _, state, f| {
            if state != INTACT && f != Vec3::zeros() {
                contacts += 1;
            }
        });
        SolverStats {
            particles: self.state.particles.len(),
            bonds_initial: self.bonds.len(),
            bonds_intact: self.intact,
            contacts,
            neighbour_pairs: self.verlet.len(),
            coordination: self.coordination,
        }
    }

    fn timers(&self) -> &StageTimers {
        &self.timers
    }

    fn effect_names(&self) -> Vec<&'static str> {
        self.effect_names.clone()
    }
}
