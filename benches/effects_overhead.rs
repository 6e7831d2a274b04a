//! What each effect costs, for both methods: the step time with no effects, with each effect
//! alone and with all of them (criterion, one group per method), the heap each configuration
//! holds (a counting allocator: live bytes of the solver after setup and two steps), and the
//! cost of the effect hooks themselves on an empty effect list (`Stages::effects` at the four
//! stages, timed alone, as a share of the bare step). DEM: the 10,000-sphere bench specimen of
//! `dem_step`; GPD: the 20³ cube of `gpd_step` with damage, mirror walls closing at 0.05 m/s.
// criterion_group!/criterion_main! generate undocumented items; the counting global allocator
// is an `unsafe impl GlobalAlloc` forwarding to the system allocator.
#![allow(missing_docs, unsafe_code)]
use criterion::{criterion_group, criterion_main, Criterion};
use saxum_core::effect::{entry as ef, Entry, Stage};
use saxum_core::effects::{Gravity, ViscousDamping};
use saxum_core::step::Stages;
use saxum_core::{Boundary, Side, Solver, Wall};
use saxum_dem::effects::{LocalDamping, Rotation};
use saxum_gpd::effects::{ArtificialStress, ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::{Duration, Instant};

#[path = "common_dem.rs"]
mod common_dem;
#[path = "common_gpd.rs"]
mod common_gpd;

/// The system allocator, counting the live heap bytes.
struct Counting;
static LIVE: AtomicIsize = AtomicIsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LIVE.fetch_add(l.size() as isize, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size() as isize, Ordering::Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_add(new as isize - l.size() as isize, Ordering::Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn live() -> isize {
    LIVE.load(Ordering::Relaxed)
}

fn viscous() -> Entry {
    ef(ViscousDamping { ratio: 0.05 })
}

fn gravity() -> Entry {
    ef(Gravity {
        g: [0.0, -9.81, 0.0],
    })
}

fn dem_configs() -> Vec<(&'static str, Vec<Entry>)> {
    let local = || {
        ef(LocalDamping {
            lambda: 0.4,
            form: Default::default(),
        })
    };
    vec![
        ("none", vec![]),
        ("Rotation", vec![ef(Rotation)]),
        ("LocalDamping", vec![local()]),
        ("ViscousDamping", vec![viscous()]),
        ("Gravity", vec![gravity()]),
        ("all", vec![ef(Rotation), local(), viscous(), gravity()]),
    ]
}

fn gpd_configs() -> Vec<(&'static str, Vec<Entry>)> {
    let av = || {
        ef(ArtificialViscosity {
            alpha: 1.0,
            beta: 1.0,
        })
    };
    let ast = || {
        ef(ArtificialStress {
            epsilon: 0.3,
            n: 4.0,
        })
    };
    vec![
        ("none", vec![]),
        ("ArtificialViscosity", vec![av()]),
        ("ArtificialStress", vec![ast()]),
        ("KernelCorrection", vec![ef(KernelCorrection)]),
        ("ViscousDamping", vec![viscous()]),
        ("Gravity", vec![gravity()]),
        (
            "all",
            vec![av(), ast(), ef(KernelCorrection), viscous(), gravity()],
        ),
    ]
}

/// Time of the four effect hooks of one step on `s` (s), from `reps` repetitions.
fn hook_time<S: Stages>(s: &mut S, dt: f64, reps: u32) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        for stage in Stage::ALL {
            s.effects(std::hint::black_box(stage), dt);
        }
    }
    t.elapsed().as_secs_f64() / reps as f64
}

fn bench(c: &mut Criterion) {
    let pool = common_dem::pool();

    let mut g = c.benchmark_group("effects_overhead/dem 10k");
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.sample_size(10);
    let mut base_heap = 0;
    for (name, fx) in dem_configs() {
        let before = live();
        let mut s = common_dem::solver(10_000, &fx);
        let dt = s.stable_dt();
        let mut b = Boundary::default();
        common_dem::run_in(&pool, 2, || s.step(dt, &mut b));
        let heap = live() - before;
        if name == "none" {
            base_heap = heap;
            let hooks = hook_time(&mut s, dt, 100_000);
            let step = common_dem::run_in(&pool, 200, || s.step(dt, &mut b)).as_secs_f64() / 200.0;
            eprintln!(
                "effects_overhead dem: empty-list hooks {:.1} ns per step = {:.4}% of the bare step ({:.3} ms)",
                hooks * 1e9,
                100.0 * hooks / step,
                step * 1e3
            );
        }
        eprintln!(
            "effects_overhead dem {name}: heap {:.3} MB ({:+.3} MB against none)",
            heap as f64 / 1e6,
            (heap - base_heap) as f64 / 1e6
        );
        g.bench_function(name, |bch| {
            bch.iter_custom(|iters| common_dem::run_in(&pool, iters, || s.step(dt, &mut b)))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("effects_overhead/gpd 20^3");
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.sample_size(10);
    let (spec, cfg, n, dx) = common_gpd::cube();
    for (name, fx) in gpd_configs() {
        let before = live();
        let mut s = GpdSolver::new(&spec, 2500.0, &cfg, &fx, 1).unwrap();
        let l = n as f64 * dx;
        let mut b = Boundary {
            walls: vec![Wall::new(1, Side::Low, 0.0), Wall::new(1, Side::High, l)],
            grips: vec![],
        };
        b.walls[1].vel = -0.05;
        let dt = s.stable_dt();
        let step = |s: &mut GpdSolver, b: &mut Boundary| {
            s.step(dt, b);
            b.advance(dt);
        };
        common_dem::run_in(&pool, 2, || step(&mut s, &mut b));
        let heap = live() - before;
        if name == "none" {
            base_heap = heap;
            let hooks = hook_time(&mut s, dt, 100_000);
            let t = common_dem::run_in(&pool, 20, || step(&mut s, &mut b)).as_secs_f64() / 20.0;
            eprintln!(
                "effects_overhead gpd: empty-list hooks {:.1} ns per step = {:.5}% of the bare step ({:.3} ms)",
                hooks * 1e9,
                100.0 * hooks / t,
                t * 1e3
            );
        }
        eprintln!(
            "effects_overhead gpd {name}: heap {:.3} MB ({:+.3} MB against none)",
            heap as f64 / 1e6,
            (heap - base_heap) as f64 / 1e6
        );
        g.bench_function(name, |bch| {
            bch.iter_custom(|iters| common_dem::run_in(&pool, iters, || step(&mut s, &mut b)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
