//! Pair-interaction cost measured in thread CPU time (Linux `/proc/thread-self/schedstat`),
//! so that it holds on a shared machine: the set-up of `benches/gpd_pair_kernel.rs` (20³
//! lattice, h/dx = 1.3, one thread), ns per listed directed pair per step. `#[ignore]`: run
//! with `cargo test -p saxum-gpd --release --test speed -- --ignored --nocapture`.
mod common;
use common::*;
use saxum_core::effect::entry as ef;
use saxum_core::{Boundary, Solver, Vec3};
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;

fn cpu_ns() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace()
        .next()
        .and_then(|t| t.parse::<f64>().ok())
        .unwrap_or(f64::NAN)
}

#[test]
#[ignore]
fn pair_cost_cpu_time() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut cfg = elastic(10e9, 0.25);
    cfg.h_over_dx = 1.3;
    for (name, fx) in [
        ("elastic", vec![]),
        (
            "kc+av",
            vec![
                ef(KernelCorrection),
                ef(ArtificialViscosity {
                    alpha: 1.0,
                    beta: 1.0,
                }),
            ],
        ),
    ] {
        let spec = box_lattice([20; 3], 0.01, Vec3::zeros());
        let mut s = GpdSolver::new(&spec, 2500.0, &cfg, &fx, 1).unwrap();
        for v in s.particles_mut().vel.iter_mut() {
            v.x = 1e-4;
        }
        let pairs = 2 * s.stats().neighbour_pairs;
        let mut b = Boundary::default();
        let dt = s.stable_dt();
        let steps = 100;
        let ns = pool.install(|| {
            for _ in 0..5 {
                s.step(dt, &mut b);
            }
            let t0 = cpu_ns();
            for _ in 0..steps {
                s.step(dt, &mut b);
            }
            cpu_ns() - t0
        });
        println!(
            "gpd pair cost {name}: {:.1} ns CPU per listed directed pair per step ({pairs} pairs, 1 thread)",
            ns / (steps as f64 * pairs as f64)
        );
    }
}
