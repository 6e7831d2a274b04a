//! Construction of the solver from a scene: the effects ([`crate::effects::build`]: pair
//! terms or stage effects; effects of other methods are rejected), the particles (spatially
//! sorted), their volumes and smoothing lengths, the per-particle material constants, the
//! neighbour list and the pair rows.
//!
//! **Particle volumes and smoothing lengths.**
//! * On a lattice (`Specimen::lattice_spacing` = dx): V_i = dx^d, m_i = ρ·dx^d, one kernel
//!   of h = h_over_dx·dx, walls at the half cell dx/2.
//! * On any other specimen (a compacted packing or an imported `x y z r` file; 3D only):
//!   the specimen volume V (`Specimen::reference_volume`: the generating shape's volume, or
//!   for an import the bounding box of the particle surfaces) is shared in proportion to
//!   r³, V_i = V·r_i³/Σ_k r_k³, m_i = ρ·V_i. The sum is V exactly, so the specimen has the
//!   scene's density and mass; the share follows the sphere volumes because a compacted
//!   packing has a nearly uniform local solid fraction, so a particle's Voronoi cell is
//!   close to its sphere volume over that fraction, and the r³ share needs no tessellation
//!   clipped against the specimen surface. The residual scatter of the true cell volumes
//!   is a first-order kernel error that the kernel correction (below) removes from the
//!   velocity gradient. Each particle's cell size is s_i = V_i^(1/3) (its local spacing)
//!   and its smoothing length h_i = h_over_dx·s_i (∝ r_i); a pair uses the symmetric
//!   h_ij = (h_i + h_j)/2, so ∇_iW_ij = −∇_jW_ji and the pair forces stay antisymmetric
//!   (momentum is conserved). The neighbour list takes the pairs within
//!   h_i + h_j = 2h_ij (`Cutoff::RadiusSum` on the sphere radii, h_i/r_i being one
//!   constant). The wall contact face of a particle is s_i/2 from its centre. The
//!   quantities that need one length use the mean cell size s̄ = mean of V_i^(1/3)
//!   ([`GpdState::dx`]): the Verlet skin 0.3·s̄, the clumping and
//!   fragment measures; the gradient-cache tolerance uses the smallest cell size (so the
//!   bound on the change of every pair separation holds for the smallest pair); the
//!   artificial-stress reference W(Δ) is taken per pair at Δ_ij = h_ij/h_over_dx; the time
//!   step is C·min_i h_i/(c_p,i + |v_i|); a crack's area is ((s_i + s_j)/2)².
//! * **Kernel correction on irregular sets**: with `GpdConfig::auto_correction` (default
//!   true) the correction runs on every specimen that is not a lattice, whether the effect
//!   list names `KernelCorrection` or not (it is then listed among the active effects as
//!   automatic); on a lattice it runs only when listed. Without it an irregular set does
//!   not reproduce a uniform strain.
//!
//! **Heterogeneity**: E_i = E·w_E and strength factor w_S, each w = (−ln(1 − r))^(1/m) with
//! r = `rng::unit(seed, tag, original id, 0)` (tag 1 strength, tag 2 modulus), so a particle's
//! draw depends on its id only; with `normalize_mean`, w is divided by Γ(1 + 1/m) so that its
//! mean is 1.

use super::{GpdSolver, Irregular, WallFace};
use crate::config::{GpdBoundaryConfig, GpdConfig, MomentumForm};
use crate::criterion;
use crate::damage::DamageLaw;
use crate::kernel::Kernel;
use crate::state::{GpdState, MatState, Props};
use crate::GpdError;
use saxum_core::effect::Placement;
use saxum_core::neighbor::{Cutoff, VerletList};
use saxum_core::specimen::Specimen;
use saxum_core::{rng, ActiveEffect, EffectParams, Mat3, ParticleSet, StageTimers, Vec3};
use std::borrow::Borrow;

/// How the automatic kernel correction of an irregular set is listed.
pub const AUTO_CORRECTION: &str =
    "correction, material and momentum passes; automatic: the specimen is not a lattice";

impl GpdSolver {
    /// Builds a solver for a specimen (lattice, packing or import) of density `density`
    /// (kg/m³) with the scene's GPD parameters, effects and seed. Rejects effects of other
    /// methods, naming them, and a 2D run on a specimen that is not a lattice.
    pub fn new<E: Borrow<dyn EffectParams>>(
        specimen: &Specimen,
        density: f64,
        cfg: &GpdConfig,
        effects: &[E],
        seed: u64,
    ) -> Result<GpdSolver, GpdError> {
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
        let list: Vec<&dyn EffectParams> = effects.iter().map(|e| e.borrow()).collect();
        let built = crate::effects::build(&list)?;
        let mut opts = built.pair;
        let mut active = built.active;
        let n = specimen.len();
        let (particles, dx, irr) = match specimen.lattice_spacing {
            Some(dx) => {
                // Lattice: mass ρ dx^d, radius dx/2.
                let mut particles =
                    ParticleSet::from_spheres(&specimen.centers, &vec![0.5 * dx; n], density);
                let m = density * dx.powi(dim as i32);
                particles.mass.iter_mut().for_each(|x| *x = m);
                particles.spatial_sort(dx);
                (particles, dx, None)
            }
            None => {
                let (particles, geom) = irregular(specimen, density, cfg, dim)?;
                (particles, geom.mean_cell, Some(geom))
            }
        };
        if irr.is_some() && cfg.auto_correction && !opts.correction {
            opts.correction = true;
            active.push(ActiveEffect {
                name: "KernelCorrection",
                placement: Placement::PairTerm(AUTO_CORRECTION),
            });
        }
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
            vol: particles.mass.iter().map(|m| m / density).collect(),
            cracked: vec![false; n],
            sig_rho2: vec![Mat3::zeros(); n],
            particles,
            props,
            mat,
            dx,
            dim,
            omega_ref,
            damped: 0.0,
            body_work: 0.0,
            fracture: 0.0,
            viscosity: 0.0,
            artificial_stress: 0.0,
            dmg_prev: Vec::new(),
        };
        let h = cfg.h_over_dx * dx;
        let kernel = Kernel::new(cfg.kernel, h, dim);
        // The neighbour cutoff 2h, or h_i + h_j on an irregular set; the gradient-cache
        // tolerance from the smallest cell.
        let (cutoff, min_cell) = match &irr {
            None => (Cutoff::Fixed(kernel.support()), dx),
            Some(g) => (Cutoff::RadiusSum(g.h_over_r), g.min_cell),
        };
        let factor = cfg.boundary.factor();
        let wall_face = match cfg.boundary {
            GpdBoundaryConfig::Mirror { .. } => WallFace::Mirror,
            GpdBoundaryConfig::Penalty { .. } => WallFace::HalfCell,
        };
        let d = &cfg.damage;
        let mut s = GpdSolver {
            effects: built.set,
            active,
            kernel,
            opts,
            crit: cfg.criterion.as_ref().map(criterion::from_config),
            law: DamageLaw {
                residual: d.residual,
                ultimate: d.ultimate_tensile_ratio,
                crack_damage: d.crack_damage,
                unilateral: d.unilateral,
                softening: d.softening.strain_ratio(),
                crack_band: d.softening.crack_band(),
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
            power: Vec::new(),
            gpower: Vec::new(),
            list: VerletList::new(cutoff, 0.3 * dx, false),
            slots: Vec::new(),
            sf: Vec::new(),
            sstart: Vec::new(),
            cmat: vec![Mat3::zeros(); n],
            dens: vec![0.0; n],
            bmat: opts.correction.then(|| vec![Mat3::identity(); n]),
            rart: opts.art_stress.map(|_| vec![Mat3::zeros(); n]),
            w_dx: kernel.w(dx),
            grad_tol2: (0.5 * cfg.gradient_refresh * min_cell).powi(2),
            grad_ref: Vec::new(),
            grad_epoch: None,
            grad_refreshes: 0,
            cracks: Vec::new(),
            bonds_initial: 0,
            wall_contacts: 0,
            time: 0.0,
            steps: 0,
            timers: StageTimers::default(),
            irr,
            h_over_dx: cfg.h_over_dx,
            momentum: cfg.momentum,
            q0: None,
            st,
        };
        s.rebuild_if_needed(true);
        let consistent = match cfg.momentum {
            MomentumForm::Auto => s.irr.is_some(),
            MomentumForm::Symmetric => false,
            MomentumForm::Consistent => true,
        };
        if consistent {
            let h = s.kernel.h;
            let hs = s.h_slice();
            let r = super::consistency::Residual::new(
                specimen,
                &s.st.particles.pos,
                |i| hs.get(i).copied().unwrap_or(h),
                cfg.residual_refresh,
            );
            s.q0 = Some(r);
        }
        let p = &s.st.particles;
        s.bonds_initial = (0..n)
            .map(|i| {
                s.list
                    .neighbours(i)
                    .iter()
                    .filter(|&&j| {
                        let j = j as usize;
                        (p.pos0[i] - p.pos0[j]).norm_squared() < s.support(i, j).powi(2)
                    })
                    .count()
            })
            .sum::<usize>()
            / 2;
        Ok(s)
    }
}

/// The particles of an irregular specimen (masses ρ·V_i, V_i = V·r_i³/Σr³, spatially sorted)
/// and their cell sizes and smoothing lengths in slot order.
fn irregular(
    specimen: &Specimen,
    density: f64,
    cfg: &GpdConfig,
    dim: usize,
) -> Result<(ParticleSet, Irregular), GpdError> {
    if dim != 3 {
        return Err(GpdError::Config(format!(
            "dimension {dim} needs a Lattice specimen (the volumes of an irregular set are 3D)"
        )));
    }
    let v = specimen.reference_volume();
    let sum_r3: f64 = specimen.radii.iter().map(|r| r * r * r).sum();
    if !(v.is_finite() && v > 0.0 && sum_r3 > 0.0) {
        return Err(GpdError::Config(format!(
            "the specimen volume must be > 0 to share it among the particles, got {v} m³"
        )));
    }
    let mut particles = ParticleSet::from_spheres(&specimen.centers, &specimen.radii, density);
    let share = v / sum_r3;
    for (m, r) in particles.mass.iter_mut().zip(&specimen.radii) {
        *m = density * share * r * r * r;
    }
    let mean_cell = (v / specimen.len() as f64).cbrt();
    particles.spatial_sort(mean_cell);
    // s_i = V_i^(1/3) = share^(1/3)·r_i, h_i = h_over_dx·s_i.
    let s_over_r = share.cbrt();
    let cell: Vec<f64> = particles.radius.iter().map(|r| s_over_r * r).collect();
    let h: Vec<f64> = cell.iter().map(|s| cfg.h_over_dx * s).collect();
    let n = cell.len() as f64;
    let geom = Irregular {
        mean_cell: cell.iter().sum::<f64>() / n,
        min_cell: cell.iter().copied().fold(f64::INFINITY, f64::min),
        h_max: h.iter().copied().fold(0.0, f64::max),
        h_over_r: cfg.h_over_dx * s_over_r,
        cell,
        h,
    };
    Ok((particles, geom))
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
