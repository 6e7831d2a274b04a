//! Construction of the solver from a scene: the effects ([`crate::effects::build`]: pair
//! terms or stage effects; effects of other methods are rejected), the particles (mass ρ·dx^d, radius dx/2, spatially sorted),
//! the per-particle material constants, the neighbour list and the pair rows.
//!
//! **Heterogeneity**: E_i = E·w_E and strength factor w_S, each w = (−ln(1 − r))^(1/m) with
//! r = `rng::unit(seed, tag, original id, 0)` (tag 1 strength, tag 2 modulus), so a particle's
//! draw depends on its id only; with `normalize_mean`, w is divided by Γ(1 + 1/m) so that its
//! mean is 1.

use super::{GpdSolver, WallFace};
use crate::config::{GpdBoundaryConfig, GpdConfig};
use crate::criterion;
use crate::damage::DamageLaw;
use crate::kernel::Kernel;
use crate::state::{GpdState, MatState, Props};
use crate::GpdError;
use saxum_core::neighbor::{Cutoff, VerletList};
use saxum_core::specimen::Specimen;
use saxum_core::{rng, EffectParams, Mat3, ParticleSet, StageTimers, Vec3};
use std::borrow::Borrow;

impl GpdSolver {
    /// Builds a solver for a lattice specimen of density `density` (kg/m³) with the scene's
    /// GPD parameters, effects and seed. Rejects effects of other methods, naming them.
    pub fn new<E: Borrow<dyn EffectParams>>(
        specimen: &Specimen,
        density: f64,
        cfg: &GpdConfig,
        effects: &[E],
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
        let list: Vec<&dyn EffectParams> = effects.iter().map(|e| e.borrow()).collect();
        let built = crate::effects::build(&list)?;
        let opts = built.pair;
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
            body_work: 0.0,
            fracture: 0.0,
            dmg_prev: Vec::new(),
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
            effects: built.set,
            active: built.active,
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
