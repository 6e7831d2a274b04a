// criterion_group!/criterion_main! generate undocumented items.
#![allow(missing_docs)]
// Shared bench specimen: a jittered cubic lattice (the packing generator had not landed when
// these benches were written), radii uniform in [0.25a, 0.5a] (Rmax/Rmin = 2), Table 2
// parameters with unbreakable bonds, mean coordination N = 10.
use saxum_core::effect::Entry;
use saxum_core::specimen::Specimen;
use saxum_core::{Solver, Vec3};
use saxum_dem::config::{DemConfig, Interaction};
use saxum_dem::DemSolver;

/// The thread pool the benches run in (`RAYON_NUM_THREADS` threads, default one per core).
pub fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .build()
        .expect("bench thread pool")
}

/// Runs `f` `iters` times on a worker of `pool` and returns the elapsed wall time (the steps
/// run inside the pool, as in `saxum run`; the caller may stay on the main thread).
pub fn run_in(
    pool: &rayon::ThreadPool,
    iters: u64,
    mut f: impl FnMut() + Send,
) -> std::time::Duration {
    pool.install(|| {
        let t = std::time::Instant::now();
        for _ in 0..iters {
            f();
        }
        t.elapsed()
    })
}

pub fn solver(n_target: usize, effects: &[Entry]) -> DemSolver {
    let nx = ((n_target as f64 / 2.0).cbrt()).round() as usize;
    let (ny, nz) = (2 * nx, nx);
    let a = 1.0 / nx as f64;
    let mut centers = Vec::new();
    let mut radii = Vec::new();
    let u = |t: u64, i: usize, k: u64| saxum_core::rng::unit(9, t, i as u64, k);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let id = centers.len();
                let jit = |m: u64| (u(1, id, m) - 0.5) * 0.1 * a;
                centers.push(Vec3::new(
                    i as f64 * a + jit(0),
                    j as f64 * a + jit(1),
                    k as f64 * a + jit(2),
                ));
                radii.push(a * (0.25 + 0.25 * u(2, id, 0)));
            }
        }
    }
    let sp = Specimen {
        centers,
        radii,
        shape: None,
        bbox_min: Vec3::repeat(-0.5 * a),
        bbox_max: Vec3::new(nx as f64 - 0.5, ny as f64 - 0.5, nz as f64 - 0.5) * a,
        lattice_spacing: None,
    };
    let cfg = DemConfig {
        young: 16e9,
        stiffness_ratio: 0.5,
        tensile_strength: 1e13,
        cohesion: 1e13,
        friction_deg: 1.0,
        residual_friction_deg: None,
        interaction: Interaction::Coordination(10.0),
        timestep_safety: 0.5,
        skin: 0.3,
        shear_increment: Default::default(),
    };
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, effects, 1).expect("bench solver");
    let p = s.particles_mut();
    for i in 0..p.len() {
        let id = p.id[i] as usize;
        p.vel[i] = Vec3::new(u(3, id, 0) - 0.5, u(3, id, 1) - 0.5, u(3, id, 2) - 0.5) * 1e-3;
    }
    s
}

/// CPU time of the whole process (user + system, all threads) in seconds, from
/// `/proc/self/stat` (clock-tick resolution); NaN where unavailable. On a loaded machine this
/// is a steadier cost measure than wall time.
#[allow(dead_code)]
pub fn cpu_time() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which is in parentheses and may contain spaces).
    let rest = match s.rfind(')') {
        Some(k) => &s[k + 2..],
        None => return f64::NAN,
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the full line, 12 and 13 here.
    match (
        f.get(11).and_then(|x| x.parse::<f64>().ok()),
        f.get(12).and_then(|x| x.parse::<f64>().ok()),
    ) {
        (Some(u), Some(st)) => (u + st) / 100.0,
        _ => f64::NAN,
    }
}
