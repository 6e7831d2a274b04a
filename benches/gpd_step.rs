//! A whole GPD step (damage on: nonlinear unified criterion, Weibull heterogeneity, kernel
//! correction, artificial viscosity, walls) on a 20³ cube, default thread count.
// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use saxum_core::effect::entry as ef;
use saxum_core::{Boundary, Side, Solver, Wall};
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;

#[path = "common_gpd.rs"]
mod common_gpd;

fn bench(c: &mut Criterion) {
    let (spec, cfg, n, dx) = common_gpd::cube();
    let m = spec.len();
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
