//! The GPD solver: a total-stress SPH solid (updated Lagrangian) with hypo-elasticity,
//! strength criterion, RFPA damage and Weibull heterogeneity (REFERENCE §3–4).
//!
//! Per step (inside the fixed stage order of [`saxum_core::solver`]), with x(t+dt) and
//! v(t+dt/2) after the drift:
//! 0. (mirror walls) the image pairs of the particles near walls in contact (`images.rs`);
//! 1. pair pass (`pairs.rs`): the listed (directed) pairs within the support 2h, compacted to
//!    the front of each particle's row (the Verlet skin pairs drop out here), with ∇_iW_ij
//!    (and the W-ratio f_ijⁿ when the artificial stress is on), reused by the following
//!    passes. With the gradient cache (`gradient_refresh` ε > 0) this pass is skipped until
//!    some particle has moved more than ε·dx/2 since it last ran or the neighbour list was
//!    rebuilt;
//! 2. (kernel correction) B_i (`correction.rs`);
//! 3. particle pass (`material.rs`): velocity gradient L_i = Σ_j V_j (v_j − v_i) ⊗ ∇̃_iW_ij,
//!    continuity dρ_i/dt = Σ_j m_j v_ij·∇̃_iW_ij; strain rate ε̇ = ½(L + Lᵀ), spin
//!    Ω = ½(L − Lᵀ); Jaumann update dS/dt = 2G(ε̇ − ⅓tr ε̇ I) + SΩᵀ + ΩS; p = K(ρ/ρ0 − 1);
//!    damage; nominal σ = −pI + S (tension positive);
//! 4. (artificial stress) R_i (`art_stress.rs`);
//! 5. momentum (`momentum.rs`): dv_i/dt = Σ_j m_j (C_i + C_j − Π_ij I + f_ijⁿ(R_i + R_j))·∇W_ij
//!    with C_i = σ_i/ρ_i² (or σ_i/ρ_i² B_i with kernel correction), formed once per particle
//!    at the end of the particle pass; the forces of the image pairs (`images.rs`) are added;
//!    with the `Consistent` form (`GpdConfig::momentum`, `consistency.rs`) less
//!    m_i (σ̄_i/ρ̄_i²)·q_i, the zeroth-order residual (recomputed when the wall contacts
//!    change) times the Shepard-averaged σ/ρ²;
//! 6. walls and grips (the wall loads, `walls.rs`), the viscous dissipation of the image
//!    pairs of the walls that hold (`energy.rs`); after the step, the crack log
//!    (`cracks.rs`) and the energy released by damage (`energy.rs`).
//!
//! The files of this module hold, besides the passes: the state types (`crate::state`,
//! re-exported here), construction and the Weibull heterogeneity (`setup.rs`), mirror walls
//! \[reconstructed\] (`images.rs`: frictionless rigid walls as planes of symmetry, modelled
//! with mirror images), wall loads, rough platens \[reconstructed\], the penalty wall and
//! grips (`walls.rs`), the crack rule \[reconstructed\] and log (`cracks.rs`), and the
//! written-out 3×3 products of the pair loops (`tensor.rs`).
//!
//! Every pass is a gather over each particle's row of pairs (rows sorted), run in parallel
//! over particles (image forces: over image pairs) with rayon and without atomics;
//! reductions (wall forces, energies) run serially in slot order, so results are
//! bit-identical for any thread count. Arrays are sized at setup and at neighbour-list
//! rebuilds; the image-pair lists are rebuilt serially each step in reused buffers (they
//! grow only when more images are needed).

mod art_stress;
mod checkpoint;
mod consistency;
mod correction;
mod cracks;
mod energy;
mod images;
mod material;
mod momentum;
mod pairs;
mod setup;
mod tensor;
mod terms;
mod walls;

pub use crate::state::{GpdState, MatState, Props};
pub use setup::gamma_1p;

use crate::criterion::StrengthCriterion;
use crate::damage::DamageLaw;
use crate::effects::PairOptions;
use crate::kernel::Kernel;
use images::ImageBuf;
use pairs::Slot;
use saxum_core::neighbor::VerletList;
use saxum_core::solver::Link;
use saxum_core::step::Stages;
use saxum_core::{
    integrate, ActiveEffect, Boundary, CrackEvent, EffectSet, Energies, Mat3, ParticleSet, Solver,
    SolverStats, Stage, StageTimers, Vec3,
};
use terms::{ArtStress, MomentumTerm, PairPower, Viscosity};

/// Where the wall contact face of a particle lies (from
/// [`GpdBoundaryConfig`](crate::config::GpdBoundaryConfig)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
enum WallFace {
    Mirror,
    HalfCell,
}

/// Per-particle geometry of an irregular set (a specimen that is not a lattice; `setup.rs`),
/// in slot order.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Irregular {
    /// Cell size s_i = V_i^(1/3) (m).
    cell: Vec<f64>,
    /// Smoothing length h_i = h_over_dx·s_i (m).
    h: Vec<f64>,
    /// Mean and smallest cell size (m).
    mean_cell: f64,
    min_cell: f64,
    /// Largest h_i (m).
    h_max: f64,
    /// h_i/r_i (one constant: V_i ∝ r_i³), the neighbour cutoff h_i + h_j on the radii.
    h_over_r: f64,
}

/// The GPD solver.
///
/// Serialised whole for checkpoints (`checkpoint`), except what is built from the scene alone
/// and holds no evolving state (`#[serde(skip)]`: the effects and their list, the pair
/// options, the strength criterion) and the timers; a field of
/// evolving state needs only to be serialisable.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct GpdSolver {
    st: GpdState,
    #[serde(skip)]
    effects: EffectSet<GpdState>,
    /// The active effects in scene order, with where they run.
    #[serde(skip)]
    active: Vec<ActiveEffect>,
    kernel: Kernel,
    #[serde(skip)]
    opts: PairOptions,
    #[serde(skip)]
    crit: Option<Box<dyn StrengthCriterion>>,
    law: DamageLaw,
    poisson: f64,
    courant: f64,
    wall_factor: f64,
    wall_face: WallFace,
    /// Mirror walls: (axis, position, velocity along the axis) of each wall slot, its contact
    /// state, and the image pairs (j, wall slot) of each particle (rows `gstart`), with their
    /// kernel gradients and the forces the images exert.
    gwall: Vec<(usize, f64, f64)>,
    gon: Vec<bool>,
    gstart: Vec<u32>,
    gpair: Vec<(u32, u32, u32)>,
    ggrad: Vec<Vec3>,
    /// Per-chunk buffers of the parallel image-pair search (with the image candidates).
    gbuf: Vec<ImageBuf>,
    /// Neighbour-list rebuilds so far.
    list_epoch: u64,
    /// When the image candidates were built: list epoch, wall contact flags, wall positions.
    gkey: Option<(u64, Vec<bool>, Vec<f64>)>,
    gforce: Vec<Vec3>,
    /// Power taken by the pair terms per slot (scratch of the momentum pass).
    #[serde(skip)]
    power: Vec<PairPower>,
    /// Power dissipated by the artificial viscosity per image pair (scratch of the image
    /// force pass; empty without the viscosity).
    #[serde(skip)]
    gpower: Vec<f64>,
    list: VerletList,
    /// Pairs within the support this step: one row per particle (its listed neighbours plus
    /// one spare slot, rows at `sstart`), the active pairs first, the count in the row's
    /// last slot.
    slots: Vec<Slot>,
    /// f_ijⁿ = (W(r_ij)/W(dx))ⁿ of the artificial stress per slot (empty without it).
    sf: Vec<f64>,
    sstart: Vec<u32>,
    /// σ_i/ρ_i² B_i (σ_i/ρ_i² without kernel correction), per slot, for the momentum sum.
    cmat: Vec<Mat3>,
    /// `m_i/V_i` per particle, refreshed with the volumes (the density of the viscosity
    /// term, computed once per particle rather than once per pair).
    dens: Vec<f64>,
    bmat: Option<Vec<Mat3>>,
    rart: Option<Vec<Mat3>>,
    w_dx: f64,
    /// Kernel-gradient cache: half the tolerated change of a pair separation, squared
    /// ((ε·dx/2)², 0 = refresh every step), the positions when the gradients were last
    /// computed, the list epoch then (None = stale), and the number of refreshes.
    grad_tol2: f64,
    grad_ref: Vec<Vec3>,
    grad_epoch: Option<u64>,
    grad_refreshes: u64,
    cracks: Vec<CrackEvent>,
    bonds_initial: usize,
    wall_contacts: usize,
    time: f64,
    steps: u64,
    #[serde(skip)]
    timers: StageTimers,
    /// Per-particle cell sizes and smoothing lengths (None on a lattice: uniform dx and h).
    irr: Option<Irregular>,
    h_over_dx: f64,
    /// The scene's momentum form (`Auto` resolved into `q0`).
    momentum: crate::config::MomentumForm,
    /// The residual q_i and wall-load factors of the `Consistent` momentum form
    /// (`consistency.rs`; None: the symmetric form).
    q0: Option<consistency::Residual>,
}

impl GpdSolver {
    /// The GPD state (particles, per-particle properties and material state).
    pub fn state(&self) -> &GpdState {
        &self.st
    }

    /// Mutable GPD state (initial velocities or stresses for verification cases).
    pub fn state_mut(&mut self) -> &mut GpdState {
        &mut self.st
    }

    /// The kernel in use.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// The kernel support 2h_ij of the pair (i, j) (2h on a lattice).
    #[inline]
    fn support(&self, i: usize, j: usize) -> f64 {
        match &self.irr {
            None => self.kernel.support(),
            Some(g) => g.h[i] + g.h[j],
        }
    }

    /// The cell size of particle i: dx on a lattice, V_i^(1/3) otherwise (m).
    #[inline]
    fn cell(&self, i: usize) -> f64 {
        match &self.irr {
            None => self.st.dx,
            Some(g) => g.cell[i],
        }
    }

    /// The post-peak law for `saxum info` (None without a strength criterion): the drop, the
    /// per-particle κ, or the crack-band energies with the range of the tensile softening
    /// ratios κ_t = ε_u/ε0 over the particles and how many of them start at the snap-back
    /// limit (κ_t ≤ 1: they take the drop).
    fn softening_line(&self) -> Option<String> {
        let crit = self.crit.as_deref()?;
        let Some(band) = self.law.crack_band else {
            return Some(if self.law.softening > 1.0 {
                format!(
                    "Linear per particle, κ = {} on both branches (not regularised)",
                    self.law.softening
                )
            } else {
                "Drop (RFPA: the stress falls to λ·peak at the threshold)".to_string()
            });
        };
        let (mut lo, mut hi, mut clamped) = (f64::INFINITY, 0.0f64, 0usize);
        for (i, pr) in self.st.props.iter().enumerate() {
            let ft = crit.tensile_strength() * pr.strength;
            let k = band.tensile_ratio(ft, pr.young, self.cell(i));
            lo = lo.min(k);
            hi = hi.max(k);
            clamped += usize::from(k <= 1.0);
        }
        let h = if self.irr.is_some() {
            "V_i^(1/3)"
        } else {
            "dx"
        };
        Some(format!(
            "Linear crack band, G_f = {} J/m², G_c = {} J/m², band h = {}·{h}; tensile \
             ε_u/ε0 = 2G_f·E/(σt²·h) from {lo:.4} to {hi:.4}; {clamped} of {} particles at the \
             snap-back limit (drop)",
            band.tensile,
            band.compressive,
            band.width,
            self.st.props.len()
        ))
    }

    /// The per-particle smoothing lengths (empty on a lattice: one h).
    fn h_slice(&self) -> &[f64] {
        self.irr.as_ref().map_or(&[], |g| &g.h)
    }

    /// Largest kernel support of any pair (m).
    fn max_support(&self) -> f64 {
        self.irr
            .as_ref()
            .map_or(self.kernel.support(), |g| 2.0 * g.h_max)
    }

    /// Smallest distance between listed neighbours over dx (the lattice spacing, or the mean
    /// cell size of an irregular set; a clumping measure).
    pub fn min_pair_distance_over_dx(&self) -> f64 {
        let p = &self.st.particles;
        let mut m = f64::INFINITY;
        for i in 0..p.len() {
            for &j in self.list.neighbours(i) {
                m = m.min((p.pos[i] - p.pos[j as usize]).norm());
            }
        }
        m / self.st.dx
    }

    /// Number of connected fragments: components of the graph of pairs closer than
    /// `factor`·dx (current configuration).
    pub fn fragments(&self, factor: f64) -> usize {
        let p = &self.st.particles;
        let n = p.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        let lim = (factor * self.st.dx).powi(2);
        for i in 0..n {
            for &j in self.list.neighbours(i) {
                let j = j as usize;
                if (p.pos[i] - p.pos[j]).norm_squared() < lim {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                    if a != b {
                        parent[a.max(b)] = a.min(b);
                    }
                }
            }
        }
        (0..n).filter(|&i| find(&mut parent, i) == i).count()
    }

    /// How many times the `Consistent` form's residual q was computed (0 with the
    /// `Symmetric` form).
    pub fn residual_refreshes(&self) -> u64 {
        self.q0.as_ref().map_or(0, |r| r.refreshes)
    }

    /// Number of times the pair gradients were computed (every step without a cache).
    pub fn gradient_refreshes(&self) -> u64 {
        self.grad_refreshes
    }

    /// The force passes of one step (pair pass when stale, kernel correction, particle
    /// pass, artificial stress, image forces, momentum), each in the variant for the listed
    /// pair options and damage.
    fn sph_passes(&mut self, dt: f64) {
        let t0 = std::time::Instant::now();
        if self.gradients_stale() {
            self.pair_pass();
            self.grad_refreshes += 1;
            if self.grad_tol2 > 0.0 {
                self.grad_ref.clear();
                self.grad_ref.extend_from_slice(&self.st.particles.pos);
                self.grad_epoch = Some(self.list_epoch);
            }
        }
        let t1 = std::time::Instant::now();
        self.timers.add("sph pairs", t1 - t0);
        let dmg_on = self.crit.is_some();
        let kc = self.opts.correction;
        if kc {
            if dmg_on {
                self.correction_pass::<true>();
            } else {
                self.correction_pass::<false>();
            }
        }
        match (kc, dmg_on) {
            (false, false) => self.material_pass::<false, false>(dt),
            (false, true) => self.material_pass::<false, true>(dt),
            (true, false) => self.material_pass::<true, false>(dt),
            (true, true) => self.material_pass::<true, true>(dt),
        }
        self.art_stress_pass();
        let t2 = std::time::Instant::now();
        self.timers.add("sph material", t2 - t1);
        let visc = self
            .opts
            .viscosity
            .map(|(alpha, beta)| Viscosity { alpha, beta });
        if kc {
            self.image_force_pass::<true>(visc);
        } else {
            self.image_force_pass::<false>(visc);
        }
        // The momentum pass with the listed pair terms, in scene-independent order.
        let power = match (visc, self.opts.art_stress.is_some()) {
            (None, false) => self.momentum(&(), dmg_on),
            (Some(v), false) => self.momentum(&v, dmg_on),
            (None, true) => self.momentum(&ArtStress, dmg_on),
            (Some(v), true) => self.momentum(&(v, ArtStress), dmg_on),
        };
        self.st.viscosity += power.viscosity * dt;
        self.st.artificial_stress += power.art_stress * dt;
        self.timers.add("sph momentum", t2.elapsed());
    }
}

impl GpdSolver {
    /// The momentum pass with the pair terms `t`, with or without damage.
    /// Returns the power taken by the pair terms (W).
    fn momentum<T: MomentumTerm>(&mut self, t: &T, dmg: bool) -> PairPower {
        if dmg {
            self.momentum_pass::<T, true>(t)
        } else {
            self.momentum_pass::<T, false>(t)
        }
    }
}

impl Solver for GpdSolver {
    fn method(&self) -> &'static str {
        "gpd"
    }
    fn particles(&self) -> &ParticleSet {
        &self.st.particles
    }
    fn particles_mut(&mut self) -> &mut ParticleSet {
        &mut self.st.particles
    }
    /// C·min_i h_i/(c_p,i + |v_i|).
    fn stable_dt(&self) -> f64 {
        let h = self.kernel.h;
        let hs = self.h_slice();
        let p = &self.st.particles;
        let m = (0..p.len())
            .map(|i| hs.get(i).copied().unwrap_or(h) / (self.st.props[i].cp + p.vel[i].norm()))
            .fold(f64::INFINITY, f64::min);
        self.courant * m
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
        out.clear();
        out.extend(
            self.st
                .sig_rho2
                .iter()
                .zip(&self.st.mat)
                .map(|(s, m)| s * (m.rho * m.rho)),
        );
    }
    fn damage(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.st.mat.iter().map(|m| m.d));
    }
    fn volumes(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&self.st.vol);
    }
    fn cracks(&self) -> &[CrackEvent] {
        &self.cracks
    }
    fn links(&self, out: &mut Vec<Link>) {
        out.clear();
        let p = &self.st.particles;
        out.extend(self.cracks.iter().map(|c| Link {
            a: p.slot_of(c.ids[0]) as u32,
            b: p.slot_of(c.ids[1]) as u32,
            broken: true,
        }));
    }
    fn energies(&self) -> Energies {
        let mut strain = 0.0;
        for (i, m) in self.st.mat.iter().enumerate() {
            let pr = &self.st.props[i];
            let om1 = 1.0 - m.d;
            let pn = if self.law.unilateral && m.p > 0.0 {
                m.p
            } else {
                om1 * m.p
            };
            let e =
                pn * m.p / (2.0 * pr.bulk) + om1 * m.s.component_mul(&m.s).sum() / (4.0 * pr.shear);
            strain += e * self.st.vol[i];
        }
        Energies {
            kinetic: self.st.particles.kinetic_energy(),
            strain,
            damped: self.st.damped,
            body_work: self.st.body_work,
            fracture: self.st.fracture,
            viscosity: self.st.viscosity,
            artificial_stress: self.st.artificial_stress,
            ..Energies::default()
        }
    }
    fn stats(&self) -> SolverStats {
        let n = self.st.particles.len();
        SolverStats {
            particles: n,
            bonds_initial: self.bonds_initial,
            bonds_intact: self.bonds_initial.saturating_sub(self.cracks.len()),
            contacts: self.wall_contacts,
            neighbour_pairs: self.list.len() / 2,
            coordination: 2.0 * self.bonds_initial as f64 / n.max(1) as f64,
        }
    }
    fn timers(&self) -> &StageTimers {
        &self.timers
    }
    fn active_effects(&self) -> Vec<ActiveEffect> {
        self.active.clone()
    }
    fn settings(&self) -> Vec<(&'static str, String)> {
        let how = match self.momentum {
            crate::config::MomentumForm::Auto => ", by Auto",
            _ => "",
        };
        let form = if let Some(r) = &self.q0 {
            format!(
                "Consistent{how} (irregular particle set: residual of a uniform stress removed, \
                 recomputed at wall contact changes and after a stretch of {:e})",
                r.tol
            )
        } else {
            format!("Symmetric{how} (momentum-conserving pair form)")
        };
        let sizes = if self.irr.is_some() {
            "per particle, h_i = h_over_dx·V_i^(1/3), pairs h_ij = (h_i + h_j)/2"
        } else {
            "uniform, h = h_over_dx·dx"
        };
        let mut out = vec![
            ("momentum", form),
            (
                "smoothing",
                format!(
                    "{:?}, h_over_dx {}, {sizes}",
                    self.kernel.kind, self.h_over_dx
                ),
            ),
        ];
        if let Some(line) = self.softening_line() {
            out.push(("softening", line));
        }
        out
    }

    fn save_state(&self) -> Result<Vec<u8>, String> {
        self.save()
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.restore(bytes)
    }
}

/// The GPD stages of the step order of [`saxum_core::step`].
impl Stages for GpdSolver {
    /// Half kick, grip velocities, rough-platen hold, drift.
    fn kick_drift(&mut self, dt: f64, boundary: &Boundary) {
        let t0 = std::time::Instant::now();
        integrate::kick(&mut self.st.particles, 0.5 * dt);
        boundary.impose_grips(&mut self.st.particles);
        self.hold_rough_ends(boundary);
        integrate::drift(&mut self.st.particles, dt);
        self.timers.add("integrate", t0.elapsed());
    }
    fn effects(&mut self, stage: Stage, dt: f64) {
        if !self.effects.is_empty_at(stage) {
            let t0 = std::time::Instant::now();
            self.effects.run(stage, &mut self.st, dt);
            self.timers.add("effects", t0.elapsed());
        }
    }
    /// Neighbour list (rebuilt past half the skin) and the mirror-wall images.
    fn neighbours(&mut self, boundary: &Boundary) {
        let t0 = std::time::Instant::now();
        self.rebuild_if_needed(false);
        self.build_images(boundary);
        self.timers.add("neighbours", t0.elapsed());
    }
    /// The SPH passes, then the wall loads and the grip forces.
    fn forces(&mut self, dt: f64, boundary: &mut Boundary) {
        self.refresh_residual(boundary);
        self.sph_passes(dt);
        let t0 = std::time::Instant::now();
        self.walls_and_grips(boundary);
        self.account_image_viscosity(dt);
        self.timers.add("walls+grips", t0.elapsed());
    }
    /// Second half kick and the rough-platen hold.
    fn kick(&mut self, dt: f64, boundary: &Boundary) {
        let t0 = std::time::Instant::now();
        integrate::kick(&mut self.st.particles, 0.5 * dt);
        self.hold_rough_ends(boundary);
        self.timers.add("integrate", t0.elapsed());
    }
    fn advance_clock(&mut self, dt: f64) {
        self.time += dt;
        self.steps += 1;
    }
    /// The crack log of the step (with a strength criterion).
    fn after_step(&mut self) {
        if self.crit.is_some() {
            let t0 = std::time::Instant::now();
            self.log_cracks();
            self.account_damage();
            self.timers.add("cracks", t0.elapsed());
        }
    }
}
