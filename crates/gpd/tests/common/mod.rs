//! Shared helpers: hand-built lattices and configs.
#![allow(dead_code, missing_docs)]
use saxum_core::effect::Entry;
use saxum_core::record::CurveRow;
use saxum_core::scene::LoadingConfig;
use saxum_core::specimen::Specimen;
use saxum_core::{Boundary, Solver, Vec3};
use saxum_gpd::config::{GpdConfig, KernelKind};
use saxum_gpd::GpdSolver;
use saxum_loading::Controller;

/// Simple-cubic lattice of nx × ny × nz particles of spacing dx, filling [lo, lo + n·dx].
pub fn box_lattice(n: [usize; 3], dx: f64, lo: Vec3) -> Specimen {
    let mut c = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                c.push(lo + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    from_centers(c, dx)
}

/// Square lattice in the z = 0 plane (2D).
pub fn rect_2d(nx: usize, ny: usize, dx: f64, lo: Vec3) -> Specimen {
    let mut c = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            c.push(lo + Vec3::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0));
        }
    }
    from_centers(c, dx)
}

pub fn from_centers(c: Vec<Vec3>, dx: f64) -> Specimen {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in &c {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let n = c.len();
    Specimen {
        centers: c,
        radii: vec![0.5 * dx; n],
        shape: None,
        bbox_min: lo - Vec3::repeat(0.5 * dx),
        bbox_max: hi + Vec3::repeat(0.5 * dx),
        lattice_spacing: Some(dx),
    }
}

pub fn elastic(young: f64, poisson: f64) -> GpdConfig {
    GpdConfig {
        young,
        poisson,
        kernel: KernelKind::CubicSpline,
        h_over_dx: 1.3,
        courant: 0.25,
        criterion: None,
        damage: Default::default(),
        heterogeneity: None,
        boundary: Default::default(),
        dimension: 3,
        gradient_refresh: 0.0,
        auto_correction: true,
        momentum: Default::default(),
        residual_refresh: 1e-3,
    }
}

/// A compacted random packing of `count` spheres (radius ratio `ratio`) in a box of edges
/// `size`, from the project's packer.
pub fn packing(size: [f64; 3], count: usize, ratio: f64, seed: u64) -> Specimen {
    use saxum_core::specimen::{generate, Shape, SpecimenConfig};
    let cfg = SpecimenConfig::Packing {
        shape: Shape::Box { size },
        count,
        radius_ratio: ratio,
        compaction: Default::default(),
    };
    generate(&cfg, seed, std::path::Path::new(".")).expect("packing")
}

/// A solver and its controller, driven as `saxum::run` does.
pub struct Test {
    pub s: GpdSolver,
    pub c: Controller,
    pub b: Boundary,
    pub dt: f64,
}

impl Test {
    pub fn new(
        spec: &Specimen,
        rho: f64,
        cfg: &GpdConfig,
        fx: &[Entry],
        loading: &LoadingConfig,
    ) -> Test {
        let mut s = GpdSolver::new(spec, rho, cfg, fx, 1).unwrap();
        let k = cfg.young / (3.0 * (1.0 - 2.0 * cfg.poisson));
        let g = cfg.young / (2.0 * (1.0 + cfg.poisson));
        let (c, b) = Controller::new(
            loading,
            spec.bbox_min,
            spec.bbox_max,
            s.particles_mut(),
            k + 4.0 * g / 3.0,
        )
        .unwrap();
        let dt = s.stable_dt();
        Test { s, c, b, dt }
    }

    /// One step: control, advance the walls, step the solver.
    pub fn step(&mut self) {
        self.c.control(&mut self.b, self.dt, self.s.time());
        self.b.advance(self.dt);
        self.s.step(self.dt, &mut self.b);
    }

    /// The curve row after the last step (boundary and particle strains).
    pub fn row(&self) -> CurveRow {
        let mut r = CurveRow::default();
        self.c.measure(&self.b, &mut r);
        self.c.measure_particles(self.s.particles(), &mut r);
        r
    }
}

/// Period of the first longitudinal mode along x of a free specimen spanning [x0, x0 + l]:
/// starts v_x = 1e-3·cos(π(x − x0)/l) and times two periods of the modal velocity
/// Σ v_x cos(π(X − x0)/l) (X the reference position) by its zero crossings (linear
/// interpolation), running at most 5·`t_exp`.
pub fn first_mode_period(s: &mut GpdSolver, x0: f64, l: f64, t_exp: f64) -> f64 {
    use std::f64::consts::PI;
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            p.vel[i].x = 1e-3 * (PI * (p.pos[i].x - x0) / l).cos();
        }
    }
    let mut b = Boundary::default();
    let dt = s.stable_dt();
    let modal = |s: &GpdSolver| {
        let p = s.particles();
        (0..p.len())
            .map(|i| p.vel[i].x * (PI * (p.pos0[i].x - x0) / l).cos())
            .sum::<f64>()
    };
    let mut prev = modal(s);
    let mut cross = Vec::new();
    let mut t = 0.0;
    while cross.len() < 5 && t < 5.0 * t_exp {
        s.step(dt, &mut b);
        t += dt;
        let e = modal(s);
        if prev.signum() != e.signum() {
            cross.push(t - dt * e / (e - prev));
        }
        prev = e;
    }
    assert!(cross.len() == 5, "fewer than two periods within 5 T");
    (cross[4] - cross[0]) / 2.0
}
