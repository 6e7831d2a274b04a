//! The bonded force kernel alone (normal + incremental shear with rotation + Mohr–Coulomb),
//! over a ~10k-sphere bonded specimen with N ≈ 10: time per bond update.
// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use saxum_core::effect::entry as ef;
use saxum_core::Solver;
use saxum_dem::effects::Rotation;
use std::time::Duration;

#[path = "common_dem.rs"]
mod common_dem;

fn bench(c: &mut Criterion) {
    // Steps run on a worker of the pool, as in `saxum run` (no hand-off from the main thread
    // per parallel loop); criterion itself stays on the main thread.
    let pool = common_dem::pool();
    let mut s = common_dem::solver(10_000, &[ef(Rotation)]);
    let dt = s.stable_dt();
    let nb = s.interaction_count();
    eprintln!(
        "bond_kernel: {} spheres, {} bonds (N = {:.2}), {} threads",
        s.particles().len(),
        s.bonds_initial(),
        s.coordination(),
        rayon::current_num_threads()
    );
    // Direct estimate: wall and process CPU time per bond update.
    let reps = 400;
    let c0 = common_dem::cpu_time();
    let per = common_dem::run_in(&pool, reps, || {
        s.kernel_pass(dt);
    })
    .as_secs_f64()
        / reps as f64;
    let cpu = (common_dem::cpu_time() - c0) / reps as f64;
    eprintln!(
        "bond_kernel: wall {:.2} ns/bond, CPU {:.2} ns/bond",
        per * 1e9 / nb as f64,
        cpu * 1e9 / nb as f64
    );
    // The whole force stage (kernel + per-particle gather), its stages timed.
    let mut bnd = saxum_core::Boundary::default();
    common_dem::run_in(&pool, reps, || s.compute_forces(dt, &mut bnd));
    eprintln!("force stage, {reps} passes:\n{}", s.timers().report());
    let mut g = c.benchmark_group("bond_kernel");
    g.throughput(Throughput::Elements(nb as u64));
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.sample_size(20);
    g.bench_function("10k", |b| {
        b.iter_custom(|iters| {
            common_dem::run_in(&pool, iters, || {
                s.kernel_pass(dt);
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
