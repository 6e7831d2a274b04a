//! A whole bonded-DEM step (kick, drift, neighbour check, bonds, gather, Rotation, local
//! damping 0.4) at 10k and 100k spheres. Throughput is particle-steps; the ns per bond per
//! step is printed from the measured mean. `SAXUM_BENCH_N=1000,10000` picks other sizes (cache
//! studies). Steps run on a worker of the pool, as in `saxum run`.
// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use saxum_core::effect::entry as ef;
use saxum_core::{Boundary, Solver};
use saxum_dem::effects::{LocalDamping, Rotation};
use std::time::Duration;

#[path = "common_dem.rs"]
mod common_dem;

fn bench(c: &mut Criterion) {
    // Steps run on a worker of the pool, as in `saxum run` (no hand-off from the main thread
    // per parallel loop); criterion itself stays on the main thread.
    let pool = common_dem::pool();
    // Sizes: 10k and 100k, or the comma-separated list in SAXUM_BENCH_N (for cache studies).
    let sizes: Vec<usize> = std::env::var("SAXUM_BENCH_N")
        .ok()
        .and_then(|s| s.split(',').map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![10_000, 100_000]);
    let mut g = c.benchmark_group("dem_step");
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(4));
    g.sample_size(10);
    for n in sizes {
        let effects = [
            ef(Rotation),
            ef(LocalDamping {
                lambda: 0.4,
                form: Default::default(),
            }),
        ];
        let mut s = common_dem::solver(n, &effects);
        let dt = s.stable_dt();
        let mut b = Boundary::default();
        let (np, nb) = (s.particles().len(), s.interaction_count());
        // Direct estimate, printed for the report.
        // Wall time and process CPU time (all threads; clock-tick resolution, so the run is
        // sized to a few seconds at the optimised speed): on a loaded machine the CPU time is the steadier figure.
        // The steps run in 20 batches: the mean is the figure; the fastest batch shows how
        // fast the code runs when the VM is not slowed by its host (its speed changes by up to
        // 1.3x between phases, in-cache runs as much).
        let reps = (10_000_000 / np).max(20);
        let batch = (reps / 20).max(1);
        let c0 = common_dem::cpu_time();
        let mut total = 0.0;
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let t = common_dem::run_in(&pool, batch as u64, || s.step(dt, &mut b)).as_secs_f64();
            total += t;
            best = best.min(t / batch as f64);
        }
        let per = total / (20 * batch) as f64;
        let cpu = (common_dem::cpu_time() - c0) / (20 * batch) as f64;
        eprintln!(
            "dem_step {n}: {np} spheres, {nb} interactions, {} threads: wall {:.3} ms/step, {:.2} ns/bond/step, {:.3e} particle-steps/s; CPU {:.2} ns/bond/step ({:.3e} particle-steps per CPU-s)",
            rayon::current_num_threads(),
            per * 1e3,
            per * 1e9 / nb as f64,
            np as f64 / per,
            cpu * 1e9 / nb as f64,
            np as f64 / cpu
        );
        eprintln!(
            "dem_step {n}: fastest of 20 batches of {batch} steps: {:.2} ns/bond/step",
            best * 1e9 / nb as f64
        );
        eprintln!("{}", s.timers().report());
        g.throughput(Throughput::Elements(np as u64));
        g.bench_function(format!("{}k", n / 1000), |bch| {
            bch.iter_custom(|iters| common_dem::run_in(&pool, iters, || s.step(dt, &mut b)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
