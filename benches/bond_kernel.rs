//! The bonded force kernel alone (normal + incremental shear with rotation + Mohr–Coulomb),
//! over a ~10k-sphere bonded specimen with N ≈ 10: time per bond update.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use saxum_core::scene::EffectConfig;
use saxum_core::Solver;
use std::time::Duration;

#[path = "common_dem.rs"]
mod common_dem;

fn bench(c: &mut Criterion) {
    let mut s = common_dem::solver(10_000, &[EffectConfig::Rotation]);
    let dt = s.stable_dt();
    let nb = s.interactions().len();
    eprintln!(
        "bond_kernel: {} spheres, {} bonds (N = {:.2}), {} threads",
        s.particles().len(),
        s.bonds_initial(),
        s.coordination(),
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("bond_kernel");
    g.throughput(Throughput::Elements(nb as u64));
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.sample_size(20);
    g.bench_function("10k", |b| b.iter(|| s.kernel_pass(dt)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
