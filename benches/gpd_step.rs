//! A whole GPD step (damage on: nonlinear unified criterion, Weibull heterogeneity, kernel
//! correction, artificial viscosity, walls) on a 20³ cube, default thread count.
// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use saxum_core::effect::entry as ef;
use saxum_core::specimen::Specimen;
use saxum_core::{Boundary, Side, Solver, Vec3, Wall};
use saxum_gpd::config::{CriterionConfig, GpdConfig, KernelKind, WeibullConfig};
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;

fn bench(c: &mut Criterion) {
    let (n, dx) = (20usize, 0.005);
    let mut ctr = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                ctr.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let m = ctr.len();
    let spec = Specimen {
        centers: ctr,
        radii: vec![0.5 * dx; m],
        shape: None,
        bbox_min: Vec3::zeros(),
        bbox_max: Vec3::repeat(n as f64 * dx),
        lattice_spacing: Some(dx),
    };
    let cfg = GpdConfig {
        young: 10e9,
        poisson: 0.25,
        kernel: KernelKind::CubicSpline,
        h_over_dx: 1.3,
        courant: 0.25,
        criterion: Some(CriterionConfig::NonlinearUnified {
            sigma_c: 100e6,
            m: 10.0,
            s: 1.0,
            b: 0.5,
            tensile_strength: 8e6,
        }),
        damage: Default::default(),
        heterogeneity: Some(WeibullConfig {
            m: 3.0,
            strength: true,
            modulus: true,
            normalize_mean: false,
        }),
        boundary: Default::default(),
        dimension: 3,
        gradient_refresh: 0.0,
        auto_correction: true,
        momentum: Default::default(),
    };
    let fx = [
        ef(KernelCorrection),
        ef(ArtificialViscosity {
            alpha: 1.0,
            beta: 1.0,
        }),
    ];
    let mut s = GpdSolver::new(&spec, 2500.0, &cfg, &fx, 1).unwrap();
    let l = n as f64 * dx;
    let mut b = Boundary {
        walls: vec![Wall::new(1, Side::Low, 0.0), Wall::new(1, Side::High, l)],
        grips: vec![],
    };
    b.walls[1].vel = -0.05;
    let dt = s.stable_dt();
    c.bench_function(
        &format!("gpd_step/{m} particles, damage+kc+av+walls"),
        |bch| {
            bch.iter(|| {
                s.step(dt, &mut b);
                b.advance(dt);
            })
        },
    );
}

criterion_group! { name = benches; config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(5)); targets = bench }
criterion_main!(benches);
