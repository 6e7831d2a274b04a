//! The bonded-particle DEM solver (Scholtès & Donzé 2013 / Yade JCFpm; REFERENCE §1):
//! [`DemSolver`], its constructor and its [`Solver`] implementation. The stages of a step are
//! in submodules, each documented where it is:
//!
//! * `integrate`: the kicks and the drift (kick–drift–kick);
//! * `contacts`: the new-contact list and the double-counting rule for broken bonds;
//! * `forces`: the force stage (bonds and contacts, per-particle gather, walls and grips);
//! * `cracks`: the crack events of the bonds that broke;
//! * `walls`: the sphere–plane contacts;
//! * `timestep`: the stable time step;
//! * `stress`: the Love–Weber stress and the particle volumes.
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
//! Every per-particle sum thus has a fixed order whatever the partition of the work among
//! threads. No float atomics, no reduction whose order depends on the thread count: the
//! result is bit-for-bit the same with any number of threads.

use crate::bonds::{Bonds, Rec};
use crate::config::DemConfig;
use crate::effects::{DemState, LocalDamper};
use crate::incidence::Csr;
use crate::law::{strain_energy, Inter, Law, Par, INTACT};
use crate::setup::detect_bonds;
use crate::DemError;
use saxum_core::neighbor::{Cutoff, VerletList};
use saxum_core::scene::Validator;
use saxum_core::solver::Link;
use saxum_core::specimen::Specimen;
use saxum_core::step::Stages;
use saxum_core::{
    ActiveEffect, Boundary, CrackEvent, EffectParams, EffectSet, Energies, Mat3, Needs,
    ParticleSet, Solver, SolverStats, Stage, StageTimers, Vec3,
};
use serde::{Deserialize, Serialize};
use std::borrow::Borrow;
use std::time::Instant;

mod checkpoint;
mod contacts;
mod cracks;
mod forces;
mod integrate;
mod stress;
mod timestep;
mod walls;

pub use timestep::DT_REFRESH_STEPS;

/// The bonded-particle DEM solver.
///
/// Serialised whole for checkpoints (`checkpoint`), except what is built from the scene alone
/// (`#[serde(skip)]`: the effects, the local damper, their list) and the timers; a field of
/// evolving state needs only to be serialisable.
#[derive(Serialize, Deserialize)]
pub struct DemSolver {
    state: DemState,
    #[serde(skip)]
    effects: EffectSet<DemState>,
    /// Cundall local damping, applied fused with the second half kick (not in `effects`).
    #[serde(skip)]
    local_damping: Option<LocalDamper>,
    /// The effects in scene order.
    #[serde(skip)]
    active: Vec<ActiveEffect>,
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
    #[serde(skip)]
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
    /// Slip dissipation of the contact lists replaced at rebuilds (J).
    contact_slip: f64,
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

impl DemSolver {
    /// Builds the solver: particles of `density` (kg/m³) from the specimen, spatially sorted,
    /// bonds by `cfg.interaction`, effects from the scene list (effects of other methods are
    /// rejected, named).
    /// `seed` is kept for reproducibility records; the bonded law itself draws nothing.
    pub fn new<E: Borrow<dyn EffectParams>>(
        specimen: &Specimen,
        density: f64,
        cfg: &DemConfig,
        effects: &[E],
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
        let list: Vec<&dyn EffectParams> = effects.iter().map(|e| e.borrow()).collect();
        let built = crate::effects::build(&list)?;
        let (effect_set, local_damping) = (built.set, built.local);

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
                body_work: 0.0,
                omega_ref,
                density,
            },
            effects: effect_set,
            local_damping,
            active: built.active,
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
            contact_slip: 0.0,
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

    /// Shear force on the first sphere of interaction `k` (N).
    pub fn shear_force(&self, k: usize) -> Vec3 {
        self.inter_force(k).0.fs
    }

    /// Energy dissipated by wall friction so far (J) (the slip of bonds and contacts is in
    /// [`Solver::energies`]'s `friction`).
    pub fn wall_friction_work(&self) -> f64 {
        self.friction_work
    }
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
        self.cached_stable_dt()
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    fn step(&mut self, dt: f64, boundary: &mut Boundary) {
        saxum_core::step::step(self, dt, boundary);
    }

    fn stress(&self, out: &mut Vec<Mat3>) {
        self.love_weber_stress(out);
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
        let (bond_slip, released) = self.bonds.dissipation();
        let (cont_slip, _) = self.conts.dissipation();
        Energies {
            kinetic: p.kinetic_energy(),
            strain,
            damped: self.state.damped,
            friction: self.friction_work + self.contact_slip + bond_slip + cont_slip,
            fracture: released,
            viscosity: 0.0,
            artificial_stress: 0.0,
            body_work: self.state.body_work,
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

    fn active_effects(&self) -> Vec<ActiveEffect> {
        self.active.clone()
    }
    fn settings(&self) -> Vec<(&'static str, String)> {
        let shear = match self.law().shear {
            crate::config::ShearIncrement::AvoidRatcheting => {
                "AvoidRatcheting (Yade's default: α(v_y − v_x) − (R_x ω_x + R_y ω_y) × n)"
            }
            crate::config::ShearIncrement::ContactPoint => {
                "ContactPoint (contact-point velocity, energy-conserving)"
            }
        };
        vec![("shear increment", shear.to_string())]
    }

    fn save_state(&self) -> Result<Vec<u8>, String> {
        self.save()
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.restore(bytes)
    }
}

/// The DEM stages of the step order of [`saxum_core::step`].
impl Stages for DemSolver {
    fn kick_drift(&mut self, dt: f64, boundary: &Boundary) {
        let t0 = Instant::now();
        self.first_kick_drift(dt, boundary);
        self.timers.add("integrate", t0.elapsed());
    }
    fn effects(&mut self, stage: Stage, dt: f64) {
        if self.effects.is_empty_at(stage) {
            return;
        }
        let t0 = Instant::now();
        self.effects.run(stage, &mut self.state, dt);
        if stage == Stage::PreForce {
            self.rec_stale = true; // they may move or spin particles
        }
        self.timers.add("effects", t0.elapsed());
    }
    fn neighbours(&mut self, _boundary: &Boundary) {
        let t0 = Instant::now();
        self.update_contacts(false);
        self.timers.add("neighbours", t0.elapsed());
    }
    fn forces(&mut self, dt: f64, boundary: &mut Boundary) {
        self.compute_forces(dt, boundary);
    }
    /// The second half kick; with [`LocalDamping`](crate::effects::LocalDamping) listed, the
    /// damping (the last `PostForce` effect) and the kick in one pass.
    fn kick(&mut self, dt: f64, _boundary: &Boundary) {
        let t0 = Instant::now();
        if self.local_damping.is_some() {
            self.refresh_inverse();
            let ld = self.local_damping.as_mut().expect("checked");
            ld.damp_kick(&mut self.state, &self.inv_m, &self.inv_i, 0.5 * dt, dt);
            self.timers.add("damping+kick", t0.elapsed());
        } else {
            self.second_kick(0.5 * dt);
            self.timers.add("integrate", t0.elapsed());
        }
        // The second half kick changed the velocities and spins the records hold (the next
        // drift rewrites them; a direct `compute_forces` must not read them stale).
        self.rec_stale = true;
    }
    fn advance_clock(&mut self, dt: f64) {
        self.time += dt;
        self.steps += 1;
    }
}
