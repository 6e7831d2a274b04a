//! The GPD solver: a total-stress SPH solid (updated Lagrangian) with hypo-elasticity,
//! strength criterion, RFPA damage and Weibull heterogeneity (REFERENCE §3–4).
//!
//! Per step (inside the fixed stage order of [`saxum_core::solver`]), with x(t+dt) and
//! v(t+dt/2) after the drift:
//! 0. (mirror walls) the image pairs of the particles near walls in contact (see Walls);
//! 1. pair pass: the listed (directed) pairs within the support 2h, compacted to the front of
//!    each particle's row (the Verlet skin pairs drop out here), with ∇_iW_ij (and the
//!    W-ratio f_ijⁿ when the artificial stress is on), reused by the following passes. With
//!    the gradient cache (`gradient_refresh` ε > 0) this pass is skipped until some particle
//!    has moved more than ε·dx/2 since it last ran or the neighbour list was rebuilt: no pair
//!    separation has then changed by more than ε·dx, and the gradient error is O(ε·dx/h)
//!    (measured: bar period identical to 2e-10, plate periods to 4 digits, true-triaxial
//!    peak −0.04% at ε = 0.01);
//! 2. (kernel correction) B_i;
//! 3. particle pass: velocity gradient L_i = Σ_j V_j (v_j − v_i) ⊗ ∇̃_iW_ij, continuity
//!    dρ_i/dt = Σ_j m_j v_ij·∇̃_iW_ij; strain rate ε̇ = ½(L + Lᵀ), spin Ω = ½(L − Lᵀ);
//!    Jaumann update dS/dt = 2G(ε̇ − ⅓tr ε̇ I) + SΩᵀ + ΩS; p = K(ρ/ρ0 − 1); damage; nominal
//!    σ = −pI + S (tension positive);
//! 4. (artificial stress) R_i;
//! 5. momentum: dv_i/dt = Σ_j m_j (C_i + C_j − Π_ij I + f_ijⁿ(R_i + R_j))·∇W_ij with
//!    C_i = σ_i/ρ_i² (or σ_i/ρ_i² B_i with kernel correction, see below), formed once per
//!    particle at the end of the particle pass;
//! 6. walls and grips (the wall loads).
//!
//! **Walls \[reconstructed\]** (`GpdBoundaryConfig::Mirror`, default): a frictionless rigid wall
//! is a plane of symmetry, so it is modelled with mirror images. Before the passes, every
//! particle j within the support 2h of a wall in contact gets images reflected across that
//! wall and, near edges and corners, across two or three walls of different axes: position
//! and velocity mirrored about the moving wall, same mass and volume, σ' = RσR, B' = RBR (R
//! the reflection). Image pairs (i, j') join the kernel correction, L, continuity and the
//! momentum sum of the real particle i (no artificial stress across the images); the wall
//! load is the sum of the normal components of the image forces (slot order, serial). With
//! the images a particle next to a wall has a full support, so an elastic cube between
//! platens measures the input E, ν and K (tests/loading.rs: within 0.1% at 6 layers). A wall
//! holds while its load is compressive; when it would pull, that step's image forces are
//! taken back and it lets go until a particle's deformed cell face (λ_i·dx/2 from the centre,
//! λ_i the stretch along the normal integrated from L_aa) reaches it again.
//! `wall.stiffness` reports factor·2(K + 4G/3)·A/dx per first-layer particle.
//! **Rough platens \[reconstructed\]**: a wall with friction μ > 0 (`platen_friction`) also
//! holds the tangential velocity of its first particle layer at zero (full stick, like the
//! end nodes of a finite-element model with rough platens; the Coulomb limit is not
//! enforced); its normal direction stays with the images. Measured on an elastic 8³ cube
//! (tests/elastic.rs): the ends stay put laterally, mid-height bulges 2.7% more than with
//! frictionless platens, and the apparent modulus rises 5.7% (end constraint).
//! The earlier penalty (`GpdBoundaryConfig::Penalty`: F = k δ on particles whose half cell
//! overlaps the wall, δ = dx/2 − distance, k = factor·E_i·dx^(d−1)/(dx/2), the spring
//! standing for the half cell of material) is kept for comparison: the SPH particle already
//! carries that half cell's energy and the near-wall particles have a one-sided support,
//! which made a 10-layer cube 9% too stiff.
//!
//! Kernel correction (when listed): L and continuity use B_i∇W; the momentum equation uses
//! the work-conjugate form Σ m_j (σ_i/ρ_i² B_i + σ_j/ρ_j² B_j)∇W (antisymmetric in i, j, so
//! momentum is conserved; the cross form ½(B_i + B_j)(σ_i + σ_j) was tried and is unstable at
//! walls and too stiff).
//!
//! Every pass is a gather over each particle's row of pairs (rows sorted), run in parallel
//! over particles (image forces: over image pairs) with rayon and without atomics;
//! reductions (wall forces, energies) run serially in slot order, so results are
//! bit-identical for any thread count. Arrays are sized at setup and at neighbour-list
//! rebuilds; the image-pair lists are rebuilt serially each step in reused buffers (they
//! grow only when more images are needed).
//!
//! **Cracks \[reconstructed\]**: a pair is *broken* when both particles have D ≥
//! `crack_damage`. A broken pair interacts only while it is closed (|x_ij| < |X_ij|, the
//! reference distance): an opening broken pair drops out of L, continuity, the kernel
//! correction and the momentum sum (pair weight 0); a closed one transmits the (mostly
//! compressive) stress of its damaged particles. The artificial stress is off across broken
//! pairs. One [`CrackEvent`] is logged per pair that breaks (pairs within the support 2h in the
//! reference configuration), with the mode of the branch that damaged the particle completing
//! the pair.
//!
//! **Heterogeneity**: E_i = E·w_E and strength factor w_S, each w = (−ln(1 − r))^(1/m) with
//! r = `rng::unit(seed, tag, original id, 0)` (tag 1 strength, tag 2 modulus), so a particle's
//! draw depends on its id only.

use crate::criterion::{self, StrengthCriterion};
use crate::damage::DamageLaw;
use crate::effects::{Gravity, PairOptions, ViscousDamping};
use crate::kernel::Kernel;
use crate::GpdError;
use rayon::prelude::*;
use saxum_core::neighbor::{Cutoff, VerletList};
use saxum_core::scene::{EffectConfig, GpdBoundaryConfig, GpdConfig};
use saxum_core::solver::Link;
use saxum_core::specimen::Specimen;
use saxum_core::{
    integrate, rng, stress, Boundary, CrackEvent, CrackMode, Effect, EffectSet, Energies, Mat3,
    ParticleSet, Solver, SolverStats, Stage, StageTimers, Vec3,
};

/// Where the wall contact face of a particle lies (from [`GpdBoundaryConfig`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum WallFace {
    Mirror,
    HalfCell,
}

/// Per-particle material constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Props {
    /// Young's modulus E_i (Pa), after heterogeneity.
    pub young: f64,
    /// Bulk modulus K_i (Pa).
    pub bulk: f64,
    /// Shear modulus G_i (Pa).
    pub shear: f64,
    /// P-wave speed sqrt((K + 4G/3)/ρ0) (m/s).
    pub cp: f64,
    /// Reference density ρ0 (kg/m³).
    pub rho0: f64,
    /// Strength factor (multiplies σc, c and σt).
    pub strength: f64,
}

/// Per-particle evolving material state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatState {
    /// Density ρ (kg/m³).
    pub rho: f64,
    /// Effective (undamaged) deviatoric stress S̃ (Pa).
    pub s: Mat3,
    /// Effective pressure p̃ = K(ρ/ρ0 − 1) (Pa, compression positive).
    pub p: f64,
    /// Damage D.
    pub d: f64,
    /// Compressive threshold strain εc0 (0 until the first shear failure).
    pub eps_c0: f64,
    /// Crack crossing of this step: 0 none, 1 tensile, 2 shear.
    pub crossed: u8,
    /// Stretch λ of the particle's cell along x, y, z (current/initial length), integrated
    /// from the diagonal of the velocity gradient; places the cell faces for the walls.
    pub stretch: Vec3,
}

/// The state that effects act on: particles plus the GPD fields.
pub struct GpdState {
    /// Particles (slot order).
    pub particles: ParticleSet,
    /// Material constants per slot.
    pub props: Vec<Props>,
    /// Material state per slot.
    pub mat: Vec<MatState>,
    /// Nominal stress over ρ², σ/ρ² (tension positive), per slot.
    pub sig_rho2: Vec<Mat3>,
    /// Current volume m/ρ per slot (m³, or m² in 2D).
    pub vol: Vec<f64>,
    /// Damage per slot (copy of `mat[i].d` for the pair loops).
    pub dmg: Vec<f64>,
    /// Lattice spacing dx (m).
    pub dx: f64,
    /// Spatial dimension.
    pub dim: usize,
    /// Reference angular frequency of the lowest specimen mode (rad/s).
    pub omega_ref: f64,
    /// Energy removed by damping so far (J).
    pub damped: f64,
}

/// The GPD solver.
pub struct GpdSolver {
    st: GpdState,
    effects: EffectSet<GpdState>,
    effect_names: Vec<&'static str>,
    kernel: Kernel,
    opts: PairOptions,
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
    /// Per-chunk buffers of the parallel image-pair search.
    gbuf: Vec<ImageBuf>,
    /// Neighbour-list rebuilds so far.
    list_epoch: u64,
    /// When the image candidates were built: list epoch, wall contact flags, wall positions.
    gkey: Option<(u64, Vec<bool>, Vec<f64>)>,
    gforce: Vec<Vec3>,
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
    timers: StageTimers,
}

impl GpdSolver {
    /// Builds a solver for a lattice specimen of density `density` (kg/m³) with the scene's
    /// GPD parameters, effects and seed. Rejects DEM-only effects, naming them.
    pub fn new(
        specimen: &Specimen,
        density: f64,
        cfg: &GpdConfig,
        effects: &[EffectConfig],
        seed: u64,
    ) -> Result<GpdSolver, GpdError> {
        let dx = specimen.lattice_spacing.ok_or(GpdError::NoLatticeSpacing)?;
        if specimen.is_empty() {
            return Err(GpdError::EmptySpecimen);
        }
        let mut v = saxum_core::scene::Validator::default();
        cfg.validate(&mut v, "gpd");
        if let Some((f, m)) = v.errors.into_iter().next() {
            return Err(GpdError::Config(format!("{f}: {m}")));
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(GpdError::Config(format!(
                "density must be > 0, got {density}"
            )));
        }
        let dim = cfg.dimension as usize;
        let mut opts = PairOptions::default();
        let mut fx: Vec<Box<dyn Effect<GpdState>>> = Vec::new();
        let mut names = Vec::new();
        for e in effects {
            match *e {
                EffectConfig::Rotation | EffectConfig::LocalDamping { .. } => {
                    return Err(GpdError::UnsupportedEffect(e.name()))
                }
                EffectConfig::ViscousDamping { ratio } => {
                    fx.push(Box::new(ViscousDamping { ratio }))
                }
                EffectConfig::Gravity { g } => fx.push(Box::new(Gravity {
                    g: Vec3::new(g[0], g[1], g[2]),
                })),
                EffectConfig::ArtificialViscosity { alpha, beta } => {
                    opts.viscosity = Some((alpha, beta))
                }
                EffectConfig::ArtificialStress { epsilon, n } => {
                    opts.art_stress = Some((epsilon, n))
                }
                EffectConfig::KernelCorrection => opts.correction = true,
            }
            names.push(e.name());
        }
        // Particles: mass ρ dx^d, radius dx/2.
        let n = specimen.len();
        let mut particles =
            ParticleSet::from_spheres(&specimen.centers, &vec![0.5 * dx; n], density);
        let m = density * dx.powi(dim as i32);
        particles.mass.iter_mut().for_each(|x| *x = m);
        particles.spatial_sort(dx);
        // Heterogeneity per original id.
        let nu = cfg.poisson;
        let draw = |tag: u64, id: u32, mw: f64, norm: bool| -> f64 {
            let r = rng::unit(seed, tag, id as u64, 0);
            let u = (-(1.0 - r).ln()).powf(1.0 / mw);
            if norm {
                u / gamma_1p(1.0 / mw)
            } else {
                u
            }
        };
        let props: Vec<Props> = particles
            .id
            .iter()
            .map(|&id| {
                let (mut we, mut ws) = (1.0, 1.0);
                if let Some(w) = &cfg.heterogeneity {
                    if w.strength {
                        ws = draw(1, id, w.m, w.normalize_mean);
                    }
                    if w.modulus {
                        we = draw(2, id, w.m, w.normalize_mean);
                    }
                }
                let e = cfg.young * we;
                let k = e / (3.0 * (1.0 - 2.0 * nu));
                let g = e / (2.0 * (1.0 + nu));
                Props {
                    young: e,
                    bulk: k,
                    shear: g,
                    cp: ((k + 4.0 * g / 3.0) / density).sqrt(),
                    rho0: density,
                    strength: ws,
                }
            })
            .collect();
        let mat = vec![
            MatState {
                rho: density,
                s: Mat3::zeros(),
                p: 0.0,
                d: 0.0,
                eps_c0: 0.0,
                crossed: 0,
                stretch: Vec3::repeat(1.0),
            };
            n
        ];
        let (lo, hi) = particles.bounds();
        let lmax = (hi - lo).max();
        let omega_ref = std::f64::consts::PI * (cfg.young / density).sqrt() / lmax.max(dx);
        let st = GpdState {
            vol: vec![m / density; n],
            dmg: vec![0.0; n],
            sig_rho2: vec![Mat3::zeros(); n],
            particles,
            props,
            mat,
            dx,
            dim,
            omega_ref,
            damped: 0.0,
        };
        let h = cfg.h_over_dx * dx;
        let kernel = Kernel::new(cfg.kernel, h, dim);
        let factor = cfg.boundary.factor();
        let wall_face = match cfg.boundary {
            GpdBoundaryConfig::Mirror { .. } => WallFace::Mirror,
            GpdBoundaryConfig::Penalty { .. } => WallFace::HalfCell,
        };
        let d = &cfg.damage;
        let mut s = GpdSolver {
            effects: EffectSet::new(fx),
            effect_names: names,
            kernel,
            opts,
            crit: cfg.criterion.as_ref().map(criterion::from_config),
            law: DamageLaw {
                residual: d.residual,
                ultimate: d.ultimate_tensile_ratio,
                crack_damage: d.crack_damage,
                unilateral: d.unilateral,
                softening: d.softening.strain_ratio(),
            },
            poisson: nu,
            courant: cfg.courant,
            wall_factor: factor,
            wall_face,
            gwall: Vec::new(),
            gon: Vec::new(),
            gstart: vec![0; n + 1],
            gpair: Vec::new(),
            ggrad: Vec::new(),
            gbuf: Vec::new(),
            list_epoch: 0,
            gkey: None,
            gforce: Vec::new(),
            list: VerletList::new(Cutoff::Fixed(kernel.support()), 0.3 * dx, false),
            slots: Vec::new(),
            sf: Vec::new(),
            sstart: Vec::new(),
            cmat: vec![Mat3::zeros(); n],
            dens: vec![0.0; n],
            bmat: opts.correction.then(|| vec![Mat3::identity(); n]),
            rart: opts.art_stress.map(|_| vec![Mat3::zeros(); n]),
            w_dx: kernel.w(dx),
            grad_tol2: (0.5 * cfg.gradient_refresh * dx).powi(2),
            grad_ref: Vec::new(),
            grad_epoch: None,
            grad_refreshes: 0,
            cracks: Vec::new(),
            bonds_initial: 0,
            wall_contacts: 0,
            time: 0.0,
            steps: 0,
            timers: StageTimers::default(),
            st,
        };
        s.rebuild_if_needed(true);
        let sup2 = kernel.support().powi(2);
        let p = &s.st.particles;
        s.bonds_initial = (0..n)
            .map(|i| {
                s.list
                    .neighbours(i)
                    .iter()
                    .filter(|&&j| (p.pos0[i] - p.pos0[j as usize]).norm_squared() < sup2)
                    .count()
            })
            .sum::<usize>()
            / 2;
        Ok(s)
    }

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

    /// Smallest distance between listed neighbours over dx (a clumping measure).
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

    fn rebuild_if_needed(&mut self, force: bool) {
        let p = &self.st.particles;
        let rebuilt = if force {
            self.list.rebuild(&p.pos, &p.radius);
            true
        } else {
            self.list.update(&p.pos, &p.radius)
        };
        if rebuilt {
            self.list_epoch += 1;
            let n = p.len();
            let len = self.list.len();
            self.sstart.clear();
            self.sstart
                .extend((0..=n).map(|i| self.list.start[i] + i as u32));
            self.slots.clear();
            self.slots.reserve(len + n);
            if self.opts.art_stress.is_some() {
                self.sf.clear();
                self.sf.resize(len + n, 0.0);
            }
            for i in 0..n {
                let c = self.list.neighbours(i).len() + 1;
                self.slots.extend(std::iter::repeat_n(
                    Slot {
                        j: 0,
                        g: Vec3::zeros(),
                    },
                    c,
                ));
            }
        }
    }

    /// Pair pass: the listed pairs within the support, with ∇_iW_ij (and f_ijⁿ), compacted
    /// to the front of each particle's row.
    fn pair_pass(&mut self) {
        let pos = &self.st.particles.pos;
        let kern = self.kernel;
        let list = &self.list;
        let sup2 = kern.support().powi(2);
        let art = self.opts.art_stress.map(|(_, n)| (n, 1.0 / self.w_dx));
        let n = self.sstart.len().saturating_sub(1);
        for_each_row(
            &mut self.slots,
            &mut self.sf,
            &self.sstart,
            0,
            n,
            &|i, row: &mut [Slot], rf: &mut [f64]| {
                let xi = pos[i];
                let mut c = 0;
                // Branch-free compaction: every candidate is written to the next free slot,
                // which advances only when the pair is inside the support (the skin pairs
                // are overwritten; the row has one spare slot for the count).
                for &j in list.neighbours(i) {
                    let xij = xi - pos[j as usize];
                    let r2 = xij.norm_squared();
                    let on = r2 < sup2 && r2 > 0.0;
                    let r = r2.max(f64::MIN_POSITIVE).sqrt();
                    let s = &mut row[c];
                    s.j = j;
                    s.g = xij * kern.dw_over_r(r);
                    if let Some((nexp, inv)) = art {
                        rf[c] = (kern.w(r) * inv).powf(nexp);
                    }
                    c += on as usize;
                }
                row.last_mut().unwrap().j = c as u32;
            },
        );
    }

    /// The active pairs of particle i (after the pair pass).
    #[inline]
    fn active<'a>(slots: &'a [Slot], sstart: &[u32], i: usize) -> &'a [Slot] {
        let (a, b) = (sstart[i] as usize, sstart[i + 1] as usize);
        &slots[a..a + slots[b - 1].j as usize]
    }

    /// Mirror walls: contact states and the image pairs of this step (walls at t + dt).
    fn build_images(&mut self, b: &Boundary) {
        self.gpair.clear();
        self.ggrad.clear();
        self.gwall.clear();
        let n = self.st.particles.len();
        self.gstart.clear();
        self.gstart.resize(n + 1, 0);
        if self.wall_face != WallFace::Mirror {
            return;
        }
        let p = &self.st.particles;
        let half = 0.5 * self.st.dx;
        self.gon.resize(b.walls.len(), false);
        for (k, w) in b.walls.iter().enumerate() {
            self.gwall.push((w.axis, w.pos, w.vel));
            if !w.active {
                self.gon[k] = false;
            } else if !self.gon[k] {
                let tol = 1e-9 * self.st.dx;
                self.gon[k] =
                    (0..n).any(|i| face_gap(&p.pos[i], &self.st.mat[i].stretch, w, half) <= tol);
            }
        }
        let sup = self.kernel.support();
        let kern = self.kernel;
        let gwall = &self.gwall;
        let (gon, list, walls) = (&self.gon, &self.list, &b.walls);
        // Candidate image pairs within sup + 2·skin, rebuilt with the neighbour list, when a
        // wall contact changes or a wall has moved by more than skin/2 since: a pair's image
        // distance then changes by at most skin (particles, Verlet rule) + skin (walls), so
        // the candidates hold every pair within the support. Filtering them keeps the order
        // of the full search, so the lists are the same as searching every step.
        let skin = self.list.skin;
        let stale = match &self.gkey {
            None => true,
            Some((ep, g, wp)) => {
                *ep != self.list_epoch
                    || g.as_slice() != gon.as_slice()
                    || wp.len() != walls.len()
                    || walls
                        .iter()
                        .zip(wp)
                        .any(|(w, &x)| (w.pos - x).abs() > 0.5 * skin)
            }
        };
        let nchunks = n.div_ceil(IMAGE_CHUNK);
        self.gbuf.resize_with(nchunks, Default::default);
        let reach = sup + 2.0 * skin;
        // Fixed chunks of particles in parallel, each into its own reused buffers, then
        // concatenated in particle order (same lists whatever the thread count).
        self.gbuf.par_iter_mut().enumerate().for_each(|(c, buf)| {
            let range = c * IMAGE_CHUNK..((c + 1) * IMAGE_CHUNK).min(n);
            if stale {
                buf.cands.clear();
                buf.ccounts.clear();
                for i in range.clone() {
                    let before = buf.cands.len();
                    image_candidates(i, p, walls, gon, list, gwall, reach, buf);
                    buf.ccounts.push((buf.cands.len() - before) as u32);
                }
            }
            buf.pairs.clear();
            buf.grads.clear();
            buf.counts.clear();
            let mut at = 0usize;
            for (i, &cn) in range.zip(&buf.ccounts) {
                let before = buf.pairs.len();
                for &(ii, j, code) in &buf.cands[at..at + cn as usize] {
                    debug_assert_eq!(ii as usize, i);
                    let xij = p.pos[i] - image_pos(p.pos[j as usize], unpack(code), gwall);
                    let r = xij.norm();
                    if r < sup && r > 0.0 {
                        buf.pairs.push((ii, j, code));
                        buf.grads.push(xij * kern.dw_over_r(r));
                    }
                }
                at += cn as usize;
                buf.counts.push((buf.pairs.len() - before) as u32);
            }
        });
        if stale {
            self.gkey = Some((
                self.list_epoch,
                self.gon.clone(),
                b.walls.iter().map(|w| w.pos).collect(),
            ));
        }
        let mut k = 0usize;
        for buf in &self.gbuf {
            self.gpair.extend_from_slice(&buf.pairs);
            self.ggrad.extend_from_slice(&buf.grads);
            for &c in &buf.counts {
                self.gstart[k + 1] = self.gstart[k] + c;
                k += 1;
            }
        }
        self.gforce.resize(self.gpair.len(), Vec3::zeros());
    }

    /// Forces of the images on the real particles (one entry per image pair).
    fn image_force_pass<const KC: bool, const AV: bool>(&mut self) {
        if self.gpair.is_empty() {
            return;
        }
        let p = &self.st.particles;
        let (pos, vel, mass) = (&p.pos, &p.vel, &p.mass);
        let (dens, props, sr) = (&self.dens, &self.st.props, &self.st.sig_rho2);
        let bm = self.bmat.as_deref();
        let (gpair, ggrad, gwall) = (&self.gpair, &self.ggrad, &self.gwall);
        let (alpha, beta) = self.opts.viscosity.unwrap_or((0.0, 0.0));
        let h = self.kernel.h;
        self.gforce.par_iter_mut().enumerate().for_each(|(k, f)| {
            let (i, j, code) = gpair[k];
            let (i, j, code) = (i as usize, j as usize, unpack(code));
            let g = ggrad[k];
            let sj = image_tensor(&sr[j], code);
            let mut a = if KC {
                let bm = bm.unwrap();
                mat_vec(&sr[i], &mat_vec(&bm[i], &g))
                    + mat_vec(&sj, &mat_vec(&image_tensor(&bm[j], code), &g))
            } else {
                mat_vec(&(sr[i] + sj), &g)
            };
            if AV {
                let xij = pos[i] - image_pos(pos[j], code, gwall);
                let vij = vel[i] - image_vel(vel[j], code, gwall);
                let vx = vij.dot(&xij);
                if vx < 0.0 {
                    let mu = h * vx / (xij.norm_squared() + 0.01 * h * h);
                    let cbar = 0.5 * (props[i].cp + props[j].cp);
                    let rbar = 0.5 * (dens[i] + dens[j]);
                    a -= g * ((-alpha * cbar * mu + beta * mu * mu) / rbar);
                }
            }
            *f = a * (mass[i] * mass[j]);
        });
    }

    fn correction_pass<const DMG: bool>(&mut self) {
        let Some(bm) = &mut self.bmat else { return };
        let p = &self.st.particles;
        let (pos, pos0) = (&p.pos, &p.pos0);
        let (vol, dmg) = (&self.st.vol, &self.st.dmg);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad, gwall) = (&self.gstart, &self.gpair, &self.ggrad, &self.gwall);
        let cd = self.law.crack_damage;
        let dim = self.st.dim;
        bm.par_iter_mut().enumerate().for_each(|(i, b)| {
            let mut a = Mat3::zeros();
            for sl in Self::active(slots, sstart, i) {
                let j = sl.j as usize;
                if DMG && broken_open(i, j, pos, pos0, dmg, cd) {
                    continue;
                }
                let xji = pos[j] - pos[i];
                add_outer(&mut a, &(xji * vol[j]), &sl.g);
            }
            for k in gstart[i] as usize..gstart[i + 1] as usize {
                let (_, j, code) = gpair[k];
                let xji = image_pos(pos[j as usize], unpack(code), gwall) - pos[i];
                let j = j as usize;
                add_outer(&mut a, &(xji * vol[j]), &ggrad[k]);
            }
            if dim == 2 {
                a[(2, 2)] = 1.0;
            }
            *b = match a.try_inverse() {
                Some(inv) if a.determinant().abs() > 1e-2 => inv.transpose(),
                _ => Mat3::identity(),
            };
        });
    }

    fn material_pass<const KC: bool, const DMG: bool>(&mut self, dt: f64) {
        let p = &self.st.particles;
        let (pos, pos0, vel, mass) = (&p.pos, &p.pos0, &p.vel, &p.mass);
        let (vol, dmg, props) = (&self.st.vol, &self.st.dmg, &self.st.props);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad, gwall) = (&self.gstart, &self.gpair, &self.ggrad, &self.gwall);
        let bm = self.bmat.as_deref();
        let crit = self.crit.as_deref();
        let law = self.law;
        let nu = self.poisson;
        let cd = law.crack_damage;
        self.st
            .mat
            .par_iter_mut()
            .zip(self.st.sig_rho2.par_iter_mut())
            .zip(self.cmat.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((ms, sr), cm))| {
                let vi = vel[i];
                let bi = if KC {
                    bm.map(|b| b[i]).unwrap_or_else(Mat3::identity)
                } else {
                    Mat3::identity()
                };
                let mut l = Mat3::zeros();
                let mut drho = 0.0;
                for sl in Self::active(slots, sstart, i) {
                    let j = sl.j as usize;
                    if DMG && broken_open(i, j, pos, pos0, dmg, cd) {
                        continue;
                    }
                    let g = if KC { mat_vec(&bi, &sl.g) } else { sl.g };
                    let dv = vel[j] - vi;
                    add_outer(&mut l, &(dv * vol[j]), &g);
                    drho -= mass[j] * dv.dot(&g);
                }
                for k in gstart[i] as usize..gstart[i + 1] as usize {
                    let (_, j, code) = gpair[k];
                    let g = if KC {
                        mat_vec(&bi, &ggrad[k])
                    } else {
                        ggrad[k]
                    };
                    let dv = image_vel(vel[j as usize], unpack(code), gwall) - vi;
                    let j = j as usize;
                    add_outer(&mut l, &(dv * vol[j]), &g);
                    drho -= mass[j] * dv.dot(&g);
                }
                let pr = &props[i];
                let eps = 0.5 * (l + l.transpose());
                let om = 0.5 * (l - l.transpose());
                let tr = eps.trace();
                let dev = eps - Mat3::identity() * (tr / 3.0);
                let ds = dev * (2.0 * pr.shear) + ms.s * om.transpose() + om * ms.s;
                ms.s += ds * dt;
                // Keep S̃ symmetric and traceless against round-off.
                ms.s = 0.5 * (ms.s + ms.s.transpose());
                let t = ms.s.trace() / 3.0;
                ms.s -= Mat3::identity() * t;
                ms.rho += drho * dt;
                for a in 0..3 {
                    ms.stretch[a] *= 1.0 + l[(a, a)] * dt;
                }
                ms.p = pr.bulk * (ms.rho / pr.rho0 - 1.0);
                ms.crossed = 0;
                let sig = if DMG {
                    if let Some(c) = crit {
                        let eff = ms.s - Mat3::identity() * ms.p;
                        let s = stress::rock_principal(&eff);
                        let d0 = ms.d;
                        let (dn, mode) =
                            law.update(d0, s, pr.young, nu, c, pr.strength, &mut ms.eps_c0);
                        if dn > d0 {
                            ms.d = dn;
                            if d0 < cd && dn >= cd {
                                ms.crossed = match mode {
                                    Some(CrackMode::Tensile) => 1,
                                    _ => 2,
                                };
                            }
                        }
                    }
                    let om1 = 1.0 - ms.d;
                    let pn = if law.unilateral && ms.p > 0.0 {
                        ms.p
                    } else {
                        om1 * ms.p
                    };
                    ms.s * om1 - Mat3::identity() * pn
                } else {
                    ms.s - Mat3::identity() * ms.p
                };
                *sr = sig / (ms.rho * ms.rho);
                *cm = if KC { *sr * bi } else { *sr };
            });
        // Copy pass: volumes and damage for the next pair loops.
        let mass = &self.st.particles.mass;
        let mat = &self.st.mat;
        self.st
            .vol
            .par_iter_mut()
            .zip(self.st.dmg.par_iter_mut())
            .zip(self.dens.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((v, d), dn))| {
                *v = mass[i] / mat[i].rho;
                *d = mat[i].d;
                *dn = mass[i] / *v;
            });
    }

    fn art_stress_pass(&mut self) {
        let (Some(ra), Some((eps, _))) = (&mut self.rart, self.opts.art_stress) else {
            return;
        };
        let (sr, mat) = (&self.st.sig_rho2, &self.st.mat);
        ra.par_iter_mut().enumerate().for_each(|(i, r)| {
            let rho2 = mat[i].rho * mat[i].rho;
            let sig = sr[i] * rho2;
            let (vals, vecs) = stress::principal(&sig);
            if vals[0] <= 0.0 {
                *r = Mat3::zeros();
                return;
            }
            let mut d = Vec3::zeros();
            for k in 0..3 {
                if vals[k] > 0.0 {
                    d[k] = -eps * vals[k] / rho2;
                }
            }
            *r = vecs * Mat3::from_diagonal(&d) * vecs.transpose();
        });
    }

    fn momentum_pass<const AV: bool, const AS: bool, const DMG: bool>(&mut self) {
        let p = &mut self.st.particles;
        let (pos, pos0, vel, mass) = (&p.pos, &p.pos0, &p.vel, &p.mass);
        let (dmg, props, dens) = (&self.st.dmg, &self.st.props, &self.dens);
        let (slots, sstart, cmat) = (&self.slots, &self.sstart, &self.cmat);
        let sf = &self.sf;
        let (gstart, gforce) = (&self.gstart, &self.gforce);
        let ra = self.rart.as_deref();
        let cd = self.law.crack_damage;
        let (alpha, beta) = self.opts.viscosity.unwrap_or((0.0, 0.0));
        let h = self.kernel.h;
        p.force.par_iter_mut().enumerate().for_each(|(i, f)| {
            let ci = cmat[i];
            let mut acc = Vec3::zeros();
            if !(AV || AS || DMG) {
                // Plain elastic pairs: Σ_j m_j (C_i + C_j) g_ij = C_i Σ_j m_j g_ij +
                // Σ_j C_j (m_j g_ij), fewer operations per pair, accumulated in scalars.
                let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
                let (mut ax, mut ay, mut az) = (0.0, 0.0, 0.0);
                for sl in Self::active(slots, sstart, i) {
                    let j = sl.j as usize;
                    let m = mass[j];
                    let (gx, gy, gz) = (sl.g.x * m, sl.g.y * m, sl.g.z * m);
                    sx += gx;
                    sy += gy;
                    sz += gz;
                    let c = &cmat[j];
                    ax += c[(0, 0)] * gx + c[(0, 1)] * gy + c[(0, 2)] * gz;
                    ay += c[(1, 0)] * gx + c[(1, 1)] * gy + c[(1, 2)] * gz;
                    az += c[(2, 0)] * gx + c[(2, 1)] * gy + c[(2, 2)] * gz;
                }
                acc = Vec3::new(ax, ay, az) + ci * Vec3::new(sx, sy, sz);
            }
            let row0 = sstart[i] as usize;
            for (k, sl) in Self::active(slots, sstart, i)
                .iter()
                .enumerate()
                .filter(|_| AV || AS || DMG)
            {
                let j = sl.j as usize;
                let mut brk = false;
                if DMG && dmg[i] >= cd && dmg[j] >= cd {
                    if (pos[i] - pos[j]).norm_squared() >= (pos0[i] - pos0[j]).norm_squared() {
                        continue;
                    }
                    brk = true;
                }
                let g = sl.g;
                // σ_i/ρ_i² B_i + σ_j/ρ_j² B_j (work-conjugate to the corrected L), or
                // σ_i/ρ_i² + σ_j/ρ_j² without correction.
                let mut t = ci + cmat[j];
                if AV {
                    let xij = pos[i] - pos[j];
                    let vij = vel[i] - vel[j];
                    let vx = vij.dot(&xij);
                    if vx < 0.0 {
                        let mu = h * vx / (xij.norm_squared() + 0.01 * h * h);
                        let cbar = 0.5 * (props[i].cp + props[j].cp);
                        let rbar = 0.5 * (dens[i] + dens[j]);
                        let pi = (-alpha * cbar * mu + beta * mu * mu) / rbar;
                        // t −= Π·I (the diagonal only).
                        for d in 0..3 {
                            t[(d, d)] -= pi;
                        }
                    }
                }
                if AS && !brk {
                    let ra = ra.unwrap();
                    t += (ra[i] + ra[j]) * sf[row0 + k];
                }
                let a = mat_vec(&t, &g);
                acc += a * mass[j];
            }
            *f = acc * mass[i];
            for gf in &gforce[gstart[i] as usize..gstart[i + 1] as usize] {
                *f += gf;
            }
        });
    }

    /// Rough platens \[reconstructed\]: a wall with friction μ > 0 that is in contact holds
    /// the particles of its first layer (cell face within dx/2 of the wall, as for the
    /// contact test) without tangential velocity, like the end nodes of a finite-element
    /// model with rough platens; the normal direction stays with the mirror images. The
    /// Coulomb limit μσ_n is not enforced (full stick), and the work of the holding forces
    /// is not in the energy account. Frictionless walls (μ = 0) are untouched.
    fn hold_rough_ends(&mut self, b: &Boundary) {
        if !b.walls.iter().any(|w| w.friction > 0.0 && w.active) {
            return;
        }
        let p = &mut self.st.particles;
        let (half, mat) = (0.5 * self.st.dx, &self.st.mat);
        for (k, w) in b.walls.iter().enumerate() {
            if !(w.active && w.friction > 0.0 && self.gon.get(k).copied().unwrap_or(false)) {
                continue;
            }
            let ax = w.axis;
            for i in 0..p.len() {
                if face_gap(&p.pos[i], &mat[i].stretch, w, half) <= half {
                    for c in 0..3 {
                        if c != ax {
                            p.vel[i][c] = 0.0;
                        }
                    }
                }
            }
        }
    }

    /// True when the cached pair gradients must be recomputed: always without a tolerance,
    /// after a neighbour-list rebuild, or when some particle moved more than ε·dx/2 since
    /// the last refresh (a max-reduction, independent of the thread count).
    fn gradients_stale(&self) -> bool {
        if self.grad_tol2 <= 0.0 || self.grad_epoch != Some(self.list_epoch) {
            return true;
        }
        let pos = &self.st.particles.pos;
        if self.grad_ref.len() != pos.len() {
            return true;
        }
        let tol2 = self.grad_tol2;
        pos.par_iter()
            .zip(self.grad_ref.par_iter())
            .with_min_len(4096)
            .any(|(x, x0)| (x - x0).norm_squared() > tol2)
    }

    /// Number of times the pair gradients were computed (every step without a cache).
    pub fn gradient_refreshes(&self) -> u64 {
        self.grad_refreshes
    }

    fn forces(&mut self, dt: f64) {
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
        let av = self.opts.viscosity.is_some();
        match (kc, av) {
            (false, false) => self.image_force_pass::<false, false>(),
            (false, true) => self.image_force_pass::<false, true>(),
            (true, false) => self.image_force_pass::<true, false>(),
            (true, true) => self.image_force_pass::<true, true>(),
        }
        let as_ = self.opts.art_stress.is_some();
        macro_rules! mom {
            ($($av:literal $as:literal $d:literal),*) => {
                match (av, as_, dmg_on) {
                    $(($av, $as, $d) => self.momentum_pass::<$av, $as, $d>(),)*
                }
            };
        }
        mom!(false false false, false false true, false true false, false true true,
             true false false, true false true, true true false, true true true);
        self.timers.add("sph momentum", t2.elapsed());
    }

    fn walls_and_grips(&mut self, b: &mut Boundary) {
        b.clear_measurements();
        let p = &mut self.st.particles;
        let half = 0.5 * self.st.dx;
        let area = self.st.dx.powi(self.st.dim as i32 - 1);
        let mut contacts = 0;
        if self.wall_face == WallFace::Mirror {
            for (k, &(i, j, code)) in self.gpair.iter().enumerate() {
                let code = unpack(code);
                let single = code.iter().filter(|&&c| c != NONE).count() == 1;
                for (ax, &slot) in code.iter().enumerate() {
                    if slot == NONE {
                        continue;
                    }
                    let wall = &mut b.walls[slot as usize];
                    wall.force[ax] -= self.gforce[k][ax];
                    let i = i as usize;
                    if single
                        && i == j as usize
                        && wall.sign() * (p.pos[i][ax] - wall.pos) < 2.0 * half
                    {
                        let pr = &self.st.props[i];
                        wall.stiffness +=
                            self.wall_factor * 2.0 * (pr.bulk + 4.0 * pr.shear / 3.0) * area
                                / (2.0 * half);
                        wall.contacts += 1;
                        contacts += 1;
                    }
                }
            }
            // Compression only: a wall whose load would pull lets go (this step's image
            // forces are taken back).
            for (k, wall) in b.walls.iter_mut().enumerate() {
                if self.gon.get(k) == Some(&true) && wall.normal_load() < 0.0 {
                    self.gon[k] = false;
                    for (q, &(i, _, code)) in self.gpair.iter().enumerate() {
                        if unpack(code).contains(&(k as u8)) {
                            p.force[i as usize] -= self.gforce[q];
                        }
                    }
                    wall.clear_measurements();
                }
            }
        }
        for w in b
            .walls
            .iter_mut()
            .filter(|w| w.active && self.wall_face != WallFace::Mirror)
        {
            let (ax, sg) = (w.axis, w.sign());
            for i in 0..p.len() {
                let pr = &self.st.props[i];
                let k = self.wall_factor * pr.young * area / half;
                let d = sg * (p.pos[i][ax] - w.pos);
                if d > 2.0 * half {
                    continue;
                }
                let overlap = half - d;
                if overlap > 0.0 {
                    let f = k * overlap * sg;
                    p.force[i][ax] += f;
                    w.force[ax] -= f;
                    w.stiffness += k;
                    w.contacts += 1;
                    contacts += 1;
                }
            }
        }
        self.wall_contacts = contacts;
        for g in &mut b.grips {
            let mut f = Vec3::zeros();
            for i in 0..p.len() {
                if p.flags[i] & g.flag != 0 {
                    f += p.force[i];
                }
            }
            g.force = f;
        }
    }

    fn log_cracks(&mut self) {
        let p = &self.st.particles;
        let cd = self.law.crack_damage;
        let sup2 = self.kernel.support().powi(2);
        let area = self.st.dx.powi(self.st.dim as i32 - 1);
        for i in 0..p.len() {
            let c = self.st.mat[i].crossed;
            if c == 0 {
                continue;
            }
            for &j in self.list.neighbours(i) {
                let j = j as usize;
                if self.st.dmg[j] < cd || (p.pos0[i] - p.pos0[j]).norm_squared() >= sup2 {
                    continue;
                }
                let cj = self.st.mat[j].crossed;
                if cj != 0 && p.id[j] < p.id[i] {
                    continue; // logged from j
                }
                let mode = if cj != 0 && p.id[j] < p.id[i] { cj } else { c };
                let xij = p.pos[j] - p.pos[i];
                let r = xij.norm().max(1e-300);
                let mid = 0.5 * (p.pos[i] + p.pos[j]);
                self.cracks.push(CrackEvent {
                    step: self.steps,
                    time: self.time,
                    pos: [mid.x, mid.y, mid.z],
                    mode: if mode == 1 {
                        CrackMode::Tensile
                    } else {
                        CrackMode::Shear
                    },
                    normal: [xij.x / r, xij.y / r, xij.z / r],
                    area,
                    ids: [p.id[i].min(p.id[j]), p.id[i].max(p.id[j])],
                });
            }
        }
    }
}

/// Particles per task of [`for_each_row`].
const ROW_CHUNK: usize = 256;

/// Runs `f(i, row, row_f)` for the slot row of every particle in `lo..hi` (`slots` holds
/// exactly those rows; row i is `sstart[i]..sstart[i + 1]`; `fs` is the matching part of the
/// artificial-stress factors, or empty without them), in parallel over halves split at row
/// boundaries down to [`ROW_CHUNK`] particles. Rows are independent, so the result does not
/// depend on the split. (It replaces a `par_chunk_by_mut` on an owner index stored in every
/// slot, whose boundary search read all slots: 13% of an elastic step.)
fn for_each_row<F: Fn(usize, &mut [Slot], &mut [f64]) + Sync>(
    slots: &mut [Slot],
    fs: &mut [f64],
    sstart: &[u32],
    lo: usize,
    hi: usize,
    f: &F,
) {
    let with_f = !fs.is_empty();
    if hi - lo <= ROW_CHUNK {
        let (mut rest, mut rest_f) = (slots, fs);
        for i in lo..hi {
            let len = (sstart[i + 1] - sstart[i]) as usize;
            let (row, tail) = rest.split_at_mut(len);
            let (row_f, tail_f) = rest_f.split_at_mut(if with_f { len } else { 0 });
            f(i, row, row_f);
            (rest, rest_f) = (tail, tail_f);
        }
    } else {
        let mid = lo + (hi - lo) / 2;
        let at = (sstart[mid] - sstart[lo]) as usize;
        let (l, r) = slots.split_at_mut(at);
        let (lf, rf) = fs.split_at_mut(if with_f { at } else { 0 });
        rayon::join(
            || for_each_row(l, lf, sstart, lo, mid, f),
            || for_each_row(r, rf, sstart, mid, hi, f),
        );
    }
}

/// One pair slot of a particle's row.
#[derive(Debug, Clone, Copy)]
struct Slot {
    /// ∇_iW_ij.
    g: Vec3,
    /// Neighbour (the active count in the row's last slot).
    j: u32,
}

/// Gap between wall `w` and the near face of a particle's deformed cell (centre `x`,
/// stretches `stretch`, undeformed half cell `half`); ≤ 0 in contact.
#[inline]
fn face_gap(x: &Vec3, stretch: &Vec3, w: &saxum_core::Wall, half: f64) -> f64 {
    let ax = w.axis;
    w.sign() * (x[ax] - w.pos) - half * stretch[ax]
}

/// True when the pair (i, j) is broken and opening.
#[inline(always)]
fn broken_open(i: usize, j: usize, pos: &[Vec3], pos0: &[Vec3], dmg: &[f64], cd: f64) -> bool {
    dmg[i] >= cd
        && dmg[j] >= cd
        && (pos[i] - pos[j]).norm_squared() >= (pos0[i] - pos0[j]).norm_squared()
}

/// No wall (in an image code).
const NONE: u8 = u8::MAX;

/// Particles per parallel chunk of the image-pair search.
const IMAGE_CHUNK: usize = 256;

/// Reused per-chunk buffers of the image-pair search.
#[derive(Debug, Default, Clone)]
struct ImageBuf {
    cands: Vec<(u32, u32, u32)>,
    ccounts: Vec<u32>,
    pairs: Vec<(u32, u32, u32)>,
    grads: Vec<Vec3>,
    counts: Vec<u32>,
}

/// The candidate image pairs of real particle `i`: every non-empty choice of at most one
/// wall in contact per axis within `reach` of `i` (single, edge and corner images), and each
/// neighbour `j` of `i` (and `i` itself) whose image lies within `reach`.
#[allow(clippy::too_many_arguments)]
fn image_candidates(
    i: usize,
    p: &ParticleSet,
    walls: &[saxum_core::Wall],
    gon: &[bool],
    list: &VerletList,
    gwall: &[(usize, f64, f64)],
    reach: f64,
    buf: &mut ImageBuf,
) {
    let mut near = [[NONE; 2]; 3];
    for (k, w) in walls.iter().enumerate() {
        let (ax, sg) = (w.axis, w.sign());
        if gon[k] && sg * (p.pos[i][ax] - w.pos) < reach {
            let e = &mut near[ax];
            e[usize::from(e[0] != NONE)] = k as u8;
        }
    }
    if near.iter().all(|e| e[0] == NONE) {
        return;
    }
    for cx in 0..3 {
        for cy in 0..3 {
            for cz in 0..3 {
                let c = [cx, cy, cz];
                if c == [0, 0, 0] {
                    continue;
                }
                let mut code = [NONE; 3];
                let mut ok = true;
                for ax in 0..3 {
                    if c[ax] > 0 {
                        code[ax] = near[ax][c[ax] - 1];
                        ok &= code[ax] != NONE;
                    }
                }
                if !ok {
                    continue;
                }
                for &j in std::iter::once(&(i as u32)).chain(list.neighbours(i)) {
                    let xij = p.pos[i] - image_pos(p.pos[j as usize], code, gwall);
                    let r = xij.norm();
                    if r < reach && r > 0.0 {
                        buf.cands.push((i as u32, j, pack(code)));
                    }
                }
            }
        }
    }
}

/// Image code: the wall slot reflected across on each axis (NONE: none), packed.
#[inline]
fn pack(c: [u8; 3]) -> u32 {
    u32::from(c[0]) | u32::from(c[1]) << 8 | u32::from(c[2]) << 16
}

#[inline]
fn unpack(c: u32) -> [u8; 3] {
    [c as u8, (c >> 8) as u8, (c >> 16) as u8]
}

#[inline]
fn image_pos(mut x: Vec3, code: [u8; 3], walls: &[(usize, f64, f64)]) -> Vec3 {
    for &s in &code {
        if s != NONE {
            let (ax, at, _) = walls[s as usize];
            x = mirror(x, ax, at);
        }
    }
    x
}

#[inline]
fn image_vel(mut v: Vec3, code: [u8; 3], walls: &[(usize, f64, f64)]) -> Vec3 {
    for &s in &code {
        if s != NONE {
            let (ax, _, wv) = walls[s as usize];
            v = mirror_vel(v, ax, wv);
        }
    }
    v
}

/// `R m R` with `R` the product of the reflections in `code`: `r_ab = s_a s_b m_ab` with
/// `s_a = −1` on a mirrored axis (sign changes only, so exact).
#[inline]
fn image_tensor(m: &Mat3, code: [u8; 3]) -> Mat3 {
    let s = code.map(|c| if c != NONE { -1.0 } else { 1.0 });
    let mut r = *m;
    for (col, sc) in r.data.0.iter_mut().zip(s) {
        for (x, sr) in col.iter_mut().zip(s) {
            *x *= sr * sc;
        }
    }
    r
}

/// `x` reflected across the plane `x[ax] = at`.
#[inline]
fn mirror(mut x: Vec3, ax: usize, at: f64) -> Vec3 {
    x[ax] = 2.0 * at - x[ax];
    x
}

/// Velocity of the image of a particle moving at `v` across a wall moving at `wv` along `ax`.
#[inline]
fn mirror_vel(mut v: Vec3, ax: usize, wv: f64) -> Vec3 {
    v[ax] = 2.0 * wv - v[ax];
    v
}

/// `m · v`, written out: the same operations in the same order as nalgebra's product
/// (`Σ_c m_rc v_c` from c = 0), without its generic loops.
#[inline(always)]
fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    let c = &m.data.0;
    Vec3::new(
        c[0][0] * v.x + c[1][0] * v.y + c[2][0] * v.z,
        c[0][1] * v.x + c[1][1] * v.y + c[2][1] * v.z,
        c[0][2] * v.x + c[1][2] * v.y + c[2][2] * v.z,
    )
}

/// `m += a ⊗ b` (`m_rc += a_r b_c`), element by element.
#[inline(always)]
fn add_outer(m: &mut Mat3, a: &Vec3, b: &Vec3) {
    let c = &mut m.data.0;
    for (col, bc) in c.iter_mut().zip([b.x, b.y, b.z]) {
        col[0] += a.x * bc;
        col[1] += a.y * bc;
        col[2] += a.z * bc;
    }
}

/// Γ(1 + x) for x in (0, 2] (Lanczos approximation, |rel. error| < 1e-13).
pub fn gamma_1p(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    // Γ(1 + x) = x Γ(x); Lanczos for Γ(z), z = 1 + x ≥ 1.
    let z = x; // Γ(z + 1) with Lanczos in the (z) form
    let mut a = C[0];
    let t = z + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (z + k as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(z + 0.5) * (-t).exp() * a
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
    fn stable_dt(&self) -> f64 {
        let h = self.kernel.h;
        let p = &self.st.particles;
        let m = (0..p.len())
            .map(|i| h / (self.st.props[i].cp + p.vel[i].norm()))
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
        let t0 = std::time::Instant::now();
        integrate::kick(&mut self.st.particles, 0.5 * dt);
        {
            let p = &mut self.st.particles;
            for g in &boundary.grips {
                for i in 0..p.len() {
                    if p.flags[i] & g.flag != 0 {
                        p.vel[i] = g.vel;
                    }
                }
            }
        }
        self.hold_rough_ends(boundary);
        integrate::drift(&mut self.st.particles, dt);
        self.effects.run(Stage::PreForce, &mut self.st, dt);
        let t1 = std::time::Instant::now();
        self.timers.add("integrate", t1 - t0);
        self.rebuild_if_needed(false);
        self.build_images(boundary);
        let t2 = std::time::Instant::now();
        self.timers.add("neighbours", t2 - t1);
        self.forces(dt);
        let t3 = std::time::Instant::now();
        self.walls_and_grips(boundary);
        self.effects.run(Stage::Force, &mut self.st, dt);
        self.effects.run(Stage::PostForce, &mut self.st, dt);
        integrate::kick(&mut self.st.particles, 0.5 * dt);
        self.hold_rough_ends(boundary);
        self.time += dt;
        self.steps += 1;
        self.effects.run(Stage::PostStep, &mut self.st, dt);
        if self.crit.is_some() {
            self.log_cracks();
        }
        self.timers.add("boundary+effects", t3.elapsed());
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
    fn effect_names(&self) -> Vec<&'static str> {
        self.effect_names.clone()
    }
}
