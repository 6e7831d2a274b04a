//! GPD pair-interaction cost: one full SPH step on one thread divided by the number of
//! directed neighbour pairs (each pair is visited by the gradient, material and momentum
//! passes). Elastic, no optional effects; and with KernelCorrection + ArtificialViscosity;
//! each with the kernel gradients computed every step and with the gradient cache
//! (`gradient_refresh` = 0.01: the bench's uniform drift never reaches the tolerance, so
//! these steps reuse the gradients; the number of gradient passes is printed).
// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use saxum_core::effect::entry as ef;
use saxum_core::specimen::Specimen;
use saxum_core::{Boundary, Solver, Vec3};
use saxum_gpd::config::{GpdConfig, KernelKind};
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;

fn lattice(n: usize, dx: f64) -> Specimen {
    let mut c = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                c.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let m = c.len();
    Specimen {
        centers: c,
        radii: vec![0.5 * dx; m],
        shape: None,
        bbox_min: Vec3::zeros(),
        bbox_max: Vec3::repeat(n as f64 * dx),
        lattice_spacing: Some(dx),
    }
}

fn cfg(gradient_refresh: f64) -> GpdConfig {
    GpdConfig {
        young: 10e9,
        poisson: 0.25,
        kernel: KernelKind::CubicSpline,
        h_over_dx: 1.3,
        courant: 0.25,
        criterion: None,
        damage: Default::default(),
        heterogeneity: None,
        boundary: Default::default(),
        dimension: 3,
        gradient_refresh,
        auto_correction: true,
        momentum: Default::default(),
        residual_refresh: 1e-3,
    }
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let kc_av = || {
        vec![
            ef(KernelCorrection),
            ef(ArtificialViscosity {
                alpha: 1.0,
                beta: 1.0,
            }),
        ]
    };
    for (name, fx, grad) in [
        ("elastic", vec![], 0.0),
        ("kc+av", kc_av(), 0.0),
        ("elastic cached-grad", vec![], 0.01),
        ("kc+av cached-grad", kc_av(), 0.01),
    ] {
        let mut s = GpdSolver::new(&lattice(20, 0.01), 2500.0, &cfg(grad), &fx, 1).unwrap();
        for v in s.particles_mut().vel.iter_mut() {
            v.x = 1e-4;
        }
        let pairs = 2 * s.stats().neighbour_pairs;
        let mut b = Boundary::default();
        let dt = s.stable_dt();
        let t = std::time::Instant::now();
        pool.install(|| {
            for _ in 0..50 {
                s.step(dt, &mut b);
            }
        });
        let ns = t.elapsed().as_secs_f64() * 1e9 / (50.0 * pairs as f64);
        eprintln!(
            "gpd_pair_kernel/{name}: {ns:.1} ns per directed pair per step (1 thread, {pairs} pairs, {} gradient passes in {} steps)",
            s.gradient_refreshes(),
            s.steps()
        );
        eprintln!("stages of the 50 steps:\n{}", s.timers().report());
        c.bench_function(
            &format!("gpd_pair_kernel/{name} (step of {pairs} pairs, 1 thread)"),
            |bch| {
                bch.iter_custom(|iters| {
                    pool.install(|| {
                        let t = std::time::Instant::now();
                        for _ in 0..iters {
                            s.step(dt, &mut b);
                        }
                        t.elapsed()
                    })
                })
            },
        );
    }
}

criterion_group! { name = benches; config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3)); targets = bench }
criterion_main!(benches);
