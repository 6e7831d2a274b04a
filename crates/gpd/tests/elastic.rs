//! Elastic verification of the GPD solver (REFERENCE §5). Default resolutions are small; the
//! `#[ignore]` variants run finer ones.
mod common;
use common::*;
use saxum_core::effect::{entry as ef, Entry};
use saxum_core::effects::ViscousDamping;
use saxum_core::particles::flags;
use saxum_core::EffectParams;
use saxum_core::{Boundary, Side, Solver, Vec3, Wall};
use saxum_gpd::config::KernelKind;
use saxum_gpd::effects::{ArtificialStress, ArtificialViscosity, KernelCorrection};
use saxum_gpd::{GpdError, GpdSolver};
use std::f64::consts::PI;

/// First longitudinal mode of a free–free thin bar: v_x = V cos(πx/L); period T = 2L/c with
/// c = sqrt(E/ρ) (thin bar, lateral faces free), with the kernel-gradient cache tolerance
/// `grad` (0: gradients every step). Returns (measured, expected, gradient refreshes, steps).
fn bar_period_cached(nx: usize, nyz: usize, nu: f64, grad: f64) -> (f64, f64, u64, u64) {
    let dx = 0.01;
    let spec = box_lattice([nx, nyz, nyz], dx, Vec3::zeros());
    let mut cfg = elastic(1e9, nu);
    cfg.gradient_refresh = grad;
    let mut s = GpdSolver::new(&spec, 2000.0, &cfg, &[ef(KernelCorrection)], 1).unwrap();
    let l = nx as f64 * dx;
    let t_exp = 2.0 * l / (1e9f64 / 2000.0).sqrt();
    let t = first_mode_period(&mut s, 0.0, l, t_exp);
    (t, t_exp, s.gradient_refreshes(), s.steps())
}

/// [`bar_period_cached`] with the gradients computed every step: (measured, expected).
fn bar_period(nx: usize, nyz: usize, nu: f64) -> (f64, f64) {
    let (t, te, _, _) = bar_period_cached(nx, nyz, nu, 0.0);
    (t, te)
}

/// The kernel-gradient cache (`gradient_refresh` = 0.01): the bar's particles move far less
/// than 0.005·dx, so the gradients of the initial configuration serve the whole run (one
/// refresh); the period must agree with the every-step form to 1e-4, and the test fails
/// if the cache were recomputed every step or never used.
#[test]
fn gradient_cache_keeps_the_wave_speed() {
    let (t0, _, r0, n0) = bar_period_cached(40, 4, 0.25, 0.0);
    let (t1, te, r1, n1) = bar_period_cached(40, 4, 0.25, 0.01);
    println!(
        "bar: every step T = {t0:.6e} s ({r0} gradient passes / {n0} steps); cached T = \
         {t1:.6e} s ({r1} / {n1}); thin-bar 2L/c = {te:.6e}; difference {:.2e}",
        t1 / t0 - 1.0
    );
    assert_eq!(r0, n0);
    assert!(r1 <= 2 && n1 > 100, "{r1} refreshes in {n1} steps");
    assert!((t1 / t0 - 1.0).abs() < 1e-4);
    // Out of range: the error names the field and the value.
    let mut cfg = elastic(1e9, 0.25);
    cfg.gradient_refresh = 0.5;
    let spec = box_lattice([4, 4, 4], 0.01, Vec3::zeros());
    match GpdSolver::new(&spec, 2000.0, &cfg, saxum_core::effect::NONE, 1) {
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("gradient_refresh") && m.contains("0.5"), "{m}");
        }
        Ok(_) => panic!("gradient_refresh = 0.5 accepted"),
    }
}

#[test]
fn thin_bar_wave_speed_within_3_percent() {
    for nu in [0.25, 0.0] {
        let (t, te) = bar_period(40, 4, nu);
        let err = t / te - 1.0;
        println!(
            "thin bar nu={nu}: T = {t:.6e} s, 2L/sqrt(E/rho) = {te:.6e} s, c error {:.3}%",
            -100.0 * err
        );
        assert!(err.abs() < 0.03, "period error {err}");
    }
}

#[test]
#[ignore]
fn thin_bar_wave_speed_fine() {
    let (t, te) = bar_period(80, 8, 0.25);
    println!(
        "fine thin bar: T = {t:.6e}, expected {te:.6e}, err {:.3}%",
        100.0 * (t / te - 1.0)
    );
    assert!((t / te - 1.0).abs() < 0.03);
}

/// Quasi-static compression of a bar between two frictionless walls (axis y); E from the wall
/// force and the wall displacement.
fn wall_modulus(n: [usize; 3], kc: bool) -> f64 {
    platen_compression(n, kc, 0.0).0
}

/// [`wall_modulus`] with platens of friction `mu` (rough, no-slip images when > 0); returns
/// (apparent E / input E, mean lateral x displacement of the particles on the x-high face
/// in the mid-height layer, the same in the layer next to the upper platen).
fn platen_compression(n: [usize; 3], kc: bool, mu: f64) -> (f64, f64, f64) {
    let dx = 0.01;
    let spec = box_lattice(n, dx, Vec3::zeros());
    let young = 1e9;
    let cfg = elastic(young, 0.25);
    let mut fx = vec![ef(ViscousDamping { ratio: 0.5 })];
    if kc {
        fx.push(ef(KernelCorrection));
    }
    let mut s = GpdSolver::new(&spec, 2000.0, &cfg, &fx, 1).unwrap();
    let ly = n[1] as f64 * dx;
    let mut b = Boundary {
        walls: vec![Wall::new(1, Side::Low, 0.0), Wall::new(1, Side::High, ly)],
        grips: vec![],
    };
    for w in &mut b.walls {
        w.friction = mu;
    }
    let dt = s.stable_dt();
    let steps = 1500;
    b.walls[1].vel = -1e-4 * ly / (steps as f64 * dt);
    for k in 0..steps + 1000 {
        if k == steps {
            b.walls[1].vel = 0.0;
        }
        s.step(dt, &mut b);
        b.advance(dt);
    }
    let eps = (ly - (b.walls[1].pos - b.walls[0].pos)) / ly;
    let a = (n[0] * n[2]) as f64 * dx * dx;
    let f = 0.5 * (b.walls[1].normal_load() + b.walls[0].normal_load());
    assert_eq!(b.walls[1].contacts, n[0] * n[2]);
    assert!(b.walls[1].stiffness > 0.0);
    let p = s.particles();
    let lateral = |layer: usize| {
        let y = (layer as f64 + 0.5) * dx;
        let xs: Vec<f64> = (0..p.len())
            .filter(|&i| {
                (p.pos0[i].y - y).abs() < 0.25 * dx
                    && (p.pos0[i].x - (n[0] as f64 - 0.5) * dx).abs() < 0.25 * dx
            })
            .map(|i| p.pos[i].x - p.pos0[i].x)
            .collect();
        xs.iter().sum::<f64>() / xs.len() as f64
    };
    (f / a / eps / young, lateral(n[1] / 2), lateral(n[1] - 1))
}

/// Rough (no-slip) platens: the images reverse the tangential velocity and keep the shear
/// stress, so the platens hold the specimen ends laterally. The cube bulges (mid-height
/// lateral displacement well above that next to the platens, where frictionless platens
/// let every layer expand alike) and its apparent modulus rises above the input (end
/// constraint).
#[test]
fn rough_platens_constrain_the_ends() {
    let (e0, mid0, end0) = platen_compression([8, 8, 8], true, 0.0);
    let (e1, mid1, end1) = platen_compression([8, 8, 8], true, 0.5);
    println!(
        "cube 8³: frictionless E/E0 = {e0:.4}, lateral mid {mid0:.3e} end {end0:.3e}; \
         rough E/E0 = {e1:.4}, lateral mid {mid1:.3e} end {end1:.3e}"
    );
    assert!(
        mid0 > 0.0 && (end0 / mid0 - 1.0).abs() < 0.1,
        "frictionless: uniform expansion"
    );
    assert!(mid1 > 0.0 && end1 < 0.5 * mid1, "rough: ends held");
    assert!(e1 > e0 * 1.02, "rough platens stiffen the cube");
}

#[test]
fn compressed_bar_between_walls_gives_input_modulus() {
    let r = wall_modulus([4, 20, 4], true);
    println!("bar 4x20x4 between walls, KernelCorrection: E/E_input = {r:.4}");
    assert!((r - 1.0).abs() < 0.05, "E ratio {r}");
}

#[test]
#[ignore]
fn compressed_cube_between_walls() {
    for kc in [true, false] {
        let r = wall_modulus([10, 10, 10], kc);
        println!("cube 10^3 between walls, KernelCorrection {kc}: E/E_input = {r:.4}");
    }
}

/// A study switch of the plate tests: the environment variable `name` parsed, else `default`.
fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Support and excitation of the plate (Gray et al. 2001: L = 0.2, H = 0.02, E = 2e6,
/// ν = 0.3975, ρ = 1000, 2D plane strain).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Plate {
    /// Clamped over a block of fixed particles at x < 0, first bending mode (kL = 1.875).
    Cantilever,
    /// No support, first free–free bending mode (kL = 4.730): the bending stiffness of the
    /// discretised plate without the clamp.
    FreeFree,
    /// Clamped, first longitudinal mode v_x ∝ sin(πx/2L): the plane-strain axial stiffness.
    Axial,
}

/// One plate case: support, resolution H/dx, smoothing h/dx, kernel, artificial viscosity α
/// (β = 0; 0 = off) and further effects (kernel correction is always on unless
/// `SAXUM_PLATE_NOKC` is set).
#[derive(Clone, Debug)]
struct PlateCase {
    mode: Plate,
    ny: usize,
    h: f64,
    kernel: KernelKind,
    av: f64,
    extra: Vec<Entry>,
}

const PLATE_L: f64 = 0.2;
const PLATE_H: f64 = 0.02;
const PLATE_E: f64 = 2e6;
const PLATE_NU: f64 = 0.3975;
const PLATE_RHO: f64 = 1000.0;

impl PlateCase {
    fn new(ny: usize, h: f64, av: f64) -> PlateCase {
        PlateCase {
            mode: Plate::Cantilever,
            ny,
            h,
            kernel: KernelKind::CubicSpline,
            av,
            extra: Vec::new(),
        }
    }

    /// Study switches (environment) override the case: `SAXUM_PLATE_NY` (H/dx),
    /// `SAXUM_PLATE_H` (h/dx), `SAXUM_PLATE_AV` (α), `SAXUM_PLATE_MODE` (`free`, `axial`).
    /// Read in [`plate_period`]: `SAXUM_PLATE_AMP` (tip speed / c0, default 0.01),
    /// `SAXUM_PLATE_NOKC`, `SAXUM_PLATE_CLAMP` (fixed columns, default 4), `SAXUM_PLATE_DT`
    /// (time step factor), `SAXUM_PLATE_CROSSINGS` (zero crossings to record, default 2),
    /// `SAXUM_PLATE_TRACE` (tip, kinetic energy and, clamped, the deflection shape near the
    /// root every `SAXUM_PLATE_EVERY` steps).
    fn with_env(mut self) -> PlateCase {
        self.ny = env_or("SAXUM_PLATE_NY", self.ny);
        self.h = env_or("SAXUM_PLATE_H", self.h);
        self.av = env_or("SAXUM_PLATE_AV", self.av);
        match std::env::var("SAXUM_PLATE_MODE").as_deref() {
            Ok("free") => self.mode = Plate::FreeFree,
            Ok("axial") => self.mode = Plate::Axial,
            _ => {}
        }
        self
    }

    /// The analytic period: thin plate (plane strain) ω² = E H² k⁴/(12ρ(1 − ν²)) for the
    /// bending modes (0.2541 s clamped, 0.0399 s free–free), 4L/c with c² = E/(ρ(1 − ν²))
    /// for the axial one.
    fn reference(&self) -> f64 {
        let e = PLATE_E / (1.0 - PLATE_NU * PLATE_NU);
        let kl: f64 = match self.mode {
            Plate::Cantilever => 1.875,
            Plate::FreeFree => 4.730040744862704,
            Plate::Axial => return 4.0 * PLATE_L / (e / PLATE_RHO).sqrt(),
        };
        let omega = (kl / PLATE_L).powi(2) * (e * PLATE_H * PLATE_H / (12.0 * PLATE_RHO)).sqrt();
        2.0 * PI / omega
    }
}

/// Runs a plate case; returns the periods between successive pairs of zero crossings of the
/// mean tip displacement (the first from t = 0).
fn plate_period(c: &PlateCase) -> Vec<f64> {
    let (l, hgt) = (PLATE_L, PLATE_H);
    let dx = hgt / c.ny as f64;
    let nx = (l / dx).round() as usize;
    let nclamp: usize = match c.mode {
        Plate::FreeFree => 0,
        _ => env_or("SAXUM_PLATE_CLAMP", 4),
    };
    let spec = rect_2d(
        nx + nclamp,
        c.ny,
        dx,
        Vec3::new(-(nclamp as f64) * dx, -0.5 * hgt, 0.0),
    );
    let mut cfg = elastic(PLATE_E, PLATE_NU);
    cfg.dimension = 2;
    cfg.kernel = c.kernel;
    cfg.h_over_dx = c.h;
    cfg.gradient_refresh = env_or("SAXUM_PLATE_GRAD", 0.0);
    let mut fx = if std::env::var("SAXUM_PLATE_NOKC").is_ok() {
        vec![]
    } else {
        vec![ef(KernelCorrection)]
    };
    fx.extend_from_slice(&c.extra);
    if c.av > 0.0 {
        fx.push(ef(ArtificialViscosity {
            alpha: c.av,
            beta: 0.0,
        }));
    }
    let mut s = GpdSolver::new(&spec, PLATE_RHO, &cfg, &fx, 1).unwrap();
    // Mode shapes: clamped-free (kL = 1.875), free-free (kL = 4.730) bending.
    let shape = |kl: f64, clamped: bool| {
        let k = kl / l;
        let (m, n) = if clamped {
            (kl.sin() + kl.sinh(), kl.cos() + kl.cosh())
        } else {
            (kl.sinh() - kl.sin(), kl.cosh() - kl.cos())
        };
        move |x: f64| {
            if clamped {
                m * ((k * x).cos() - (k * x).cosh()) - n * ((k * x).sin() - (k * x).sinh())
            } else {
                m * ((k * x).cosh() + (k * x).cos()) - n * ((k * x).sinh() + (k * x).sin())
            }
        }
    };
    let f = match c.mode {
        Plate::FreeFree => shape(4.730040744862704, false),
        _ => shape(1.875, true),
    };
    let c0 = (PLATE_E / (3.0 * (1.0 - 2.0 * PLATE_NU)) / PLATE_RHO).sqrt();
    // Tip speed as a fraction of c0 (Gray et al.: 0.01).
    let amp: f64 = env_or("SAXUM_PLATE_AMP", 0.01);
    let axial = c.mode == Plate::Axial;
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            if p.pos[i].x < 0.0 {
                p.flags[i] |= flags::FIXED | flags::BOUNDARY;
            } else if axial {
                p.vel[i].x = amp * c0 * (0.5 * PI * p.pos[i].x / l).sin();
            } else {
                p.vel[i].y = amp * c0 * f(p.pos[i].x) / f(l);
            }
        }
    }
    // The particles of the lattice column nearest to reference x (found once), and their mean
    // displacement (along x for the axial mode, y otherwise).
    let column_of = |x0: f64| -> Vec<usize> {
        let p = s.particles();
        (0..p.len())
            .filter(|&i| (p.pos0[i].x - x0).abs() <= 0.5 * dx + 1e-12)
            .collect()
    };
    let mean_disp = |s: &GpdSolver, col: &[usize]| {
        let p = s.particles();
        let ax = if axial { 0 } else { 1 };
        col.iter()
            .map(|&i| p.pos[i][ax] - p.pos0[i][ax])
            .sum::<f64>()
            / col.len() as f64
    };
    let tip = column_of((nx - 1) as f64 * dx);
    let root: Vec<(f64, Vec<usize>)> = [0.05, 0.1, 0.2]
        .iter()
        .map(|&q| (q, column_of(q * l)))
        .collect();
    let mut b = Boundary::default();
    let dt = s.stable_dt() * env_or("SAXUM_PLATE_DT", 1.0);
    let ncross: usize = env_or("SAXUM_PLATE_CROSSINGS", 2);
    let trace = std::env::var("SAXUM_PLATE_TRACE").is_ok();
    let every: usize = env_or("SAXUM_PLATE_EVERY", 2000);
    let (mut prev, mut t, mut k) = (0.0f64, 0.0, 0usize);
    let mut cross = Vec::new();
    while cross.len() < ncross && t < 1.0 {
        s.step(dt, &mut b);
        t += dt;
        k += 1;
        let d = mean_disp(&s, &tip);
        if trace && k % every == 0 {
            print!("t {t:.4} tip {d:.4e} E_kin {:.4e}", s.energies().kinetic);
            if c.mode == Plate::Cantilever {
                // Deflection near the root against the clamped mode shape (a soft or
                // drifting root shows here first).
                for (q, col) in &root {
                    let u = mean_disp(&s, col) / d;
                    print!(" u({q}L)/tip {u:.4} ({:.4})", f(q * l) / f(l));
                }
            }
            println!();
        }
        if k > 20 && prev.signum() != d.signum() {
            cross.push(t - dt * d / (d - prev));
        }
        prev = d;
    }
    assert!(cross.len() == ncross, "plate did not oscillate");
    if s.gradient_refreshes() < s.steps() {
        println!(
            "  kernel gradients computed in {} of {} steps",
            s.gradient_refreshes(),
            s.steps()
        );
    }
    // Zero crossings at T/2, T, 3T/2, ...
    let mut periods = vec![cross[1]];
    for q in 1..ncross / 2 {
        periods.push(cross[2 * q + 1] - cross[2 * q - 1]);
    }
    periods
}

/// One plate case of a study: runs [`plate_period`] (with the environment's study switches),
/// prints the periods, the error of the first against [`PlateCase::reference`] and the wall
/// time (`note` describes the variant); returns the relative error of the first period.
fn plate_study(note: &str, case: PlateCase) -> f64 {
    let c = case.with_env();
    let t0 = std::time::Instant::now();
    let periods = plate_period(&c);
    let (t, te) = (periods[0], c.reference());
    println!(
        "plate {:?} H/dx = {}, {:?}, h/dx = {}, AV α = {}{note}: T = {t:.4} s (analytic {te:.4} s), error {:.2}% ({:.1} s){}",
        c.mode,
        c.ny,
        c.kernel,
        c.h,
        c.av,
        100.0 * (t / te - 1.0),
        t0.elapsed().as_secs_f64(),
        if periods.len() > 1 {
            format!("; successive periods {periods:.4?}")
        } else {
            String::new()
        }
    );
    t / te - 1.0
}

/// Default-suite plate check (H/dx = 5 and 10, h/dx = 1.75, artificial viscosity α = 0.5):
/// the period error falls with resolution. Measured: H/dx = 5 +40.3%, H/dx = 10 +11.1%
/// (27 s on two cores); H/dx = 20 +4.0% in `oscillating_plate_fine` (the 5% target).
/// Without artificial viscosity the clamped plate does not converge (H/dx = 10: +13.9%,
/// H/dx = 20: +25.0%): from about one period on, the particles next to the clamp drift and
/// the bending mode sheds energy into noise (`SAXUM_PLATE_TRACE`), while the free–free plate
/// without any clamp converges without viscosity (+26.0%, +11.9%, +6.9% at H/dx = 5, 10,
/// 20, of which ≈ 4% is the shear and rotary-inertia correction of a plate with L/H = 5 per
/// half wave). Earlier checks at H/dx = 5 that were not the cause: kernel correction off
/// (+29.3%), tip speed 0.001·c0 (+22.5%), Jaumann terms removed (+26.5%), 1 or 8 clamp
/// columns (+21.8%, +26.2%), time step ÷ 4 (+26.3%).
#[test]
fn oscillating_plate_coarse_check() {
    let e5 = plate_study("", PlateCase::new(5, 1.75, 0.5));
    let e10 = plate_study("", PlateCase::new(10, 1.75, 0.5));
    assert!(
        e10.abs() < e5.abs(),
        "no convergence: {e5} at H/dx = 5, {e10} at 10"
    );
    assert!(e10.abs() < 0.15, "H/dx = 10: {e10}");
}

/// The bending stiffness of the discretised plate without the clamp: free–free plate at
/// H/dx = 10, h/dx = 1.75, no viscosity. Measured +11.9% (+26.0% at H/dx = 5, +6.9% at
/// H/dx = 20, ≈ 4% of it the shear and rotary-inertia correction). With
/// `SAXUM_PLATE_MODE=axial` the clamped plate's first longitudinal mode checks the
/// plane-strain axial stiffness: +0.8% (at h/dx = 1.3 the full period is disturbed by the
/// lateral oscillations the excitation starts; its first quarter period is exact).
#[test]
#[ignore]
fn oscillating_plate_free_free() {
    let mut c = PlateCase::new(10, 1.75, 0.0);
    c.mode = Plate::FreeFree;
    let e = plate_study(", free-free", c);
    assert!(e.abs() < 0.15, "{e}");
}

/// Survey of smoothing length and kernel without viscosity (2 shared cores): H/dx = 5:
/// cubic h/dx 1.3 +26%, cubic 2.0 +53%; H/dx = 10: cubic 1.3 +32.5%, Wendland 1.5 +33%,
/// cubic 1.5 +18%, cubic 1.75 +13.9%, cubic 2.0 +14.9%; with α = 0.1 / 0.5 at H/dx = 10,
/// h/dx = 1.75: +11.7% / +11.1%. ~25–45 s per case.
#[test]
#[ignore]
fn oscillating_plate_survey() {
    for (ny, h, av) in [(10, 1.3, 0.0), (10, 1.75, 0.0), (10, 1.75, 0.1)] {
        plate_study("", PlateCase::new(ny, h, av));
    }
}

/// The 5% acceptance case: H/dx = 20 (~4,000 particles, ~38,000 steps), h/dx = 1.75,
/// artificial viscosity α = 0.5, β = 0. Measured: T = 0.2642 s, **+4.0%** (161 s on two
/// cores); α = 1.0: +3.8%, α = 0.2: +6.1% (too little to stop the root drift); without
/// viscosity +25.0% (the clamp-root drift described at `oscillating_plate_coarse_check`).
#[test]
#[ignore]
fn oscillating_plate_fine() {
    let e = plate_study("", PlateCase::new(20, 1.75, 0.5));
    assert!(e.abs() < 0.05, "period error {e}");
}

/// The plate with artificial stress (Gray et al. 2001 used it for the plate: ε = 0.3,
/// n = 4), H/dx = 10, h/dx = 1.75, with artificial viscosity α = 0.5. Measured: +12.9%
/// (41 s on two cores; +43.0% at H/dx = 5), against +11.1% with the viscosity alone.
/// Without the viscosity (`SAXUM_PLATE_AV=0`) the tip does not cross zero twice within 1 s
/// (second landing, 353 s on one core): the same clamp-root drift as without artificial
/// stress, which the viscosity damps.
#[test]
#[ignore]
fn oscillating_plate_artificial_stress() {
    let mut c = PlateCase::new(10, 1.75, 0.5);
    c.extra = vec![ef(ArtificialStress {
        epsilon: 0.3,
        n: 4.0,
    })];
    let e = plate_study(", artificial stress", c);
    assert!(e.abs() < 0.15, "period error {e}");
}

/// Gray et al. (2001) colliding rings, 2D: E = 1e7, ν = 0.3975, ρ = 1, radii 0.03/0.04,
/// speeds ±0.059 c0 (c0 = sqrt(K/ρ)). Returns (fragments at the end, min pair distance/dx over
/// the run, rebound: the centres recede after contact).
fn rings(dx: f64, art_stress: bool, t_end: f64) -> (usize, f64, bool) {
    let (ri, ro) = (0.03, 0.04);
    let gap = 2.0 * dx;
    let cx = ro + 0.5 * gap;
    let mut c = Vec::new();
    let n = (ro / dx).ceil() as i64 + 1;
    for side in [-1.0, 1.0] {
        for a in -n..=n {
            for bb in -n..=n {
                let (x, y) = (a as f64 * dx, bb as f64 * dx);
                let r = (x * x + y * y).sqrt();
                if r >= ri && r <= ro {
                    c.push(Vec3::new(side * cx + x, y, 0.0));
                }
            }
        }
    }
    let spec = from_centers(c, dx);
    let mut cfg = elastic(1e7, 0.3975);
    cfg.dimension = 2;
    cfg.h_over_dx = 1.5;
    let mut fx = vec![ef(ArtificialViscosity {
        alpha: 1.0,
        beta: 1.0,
    })];
    if art_stress {
        fx.push(ef(ArtificialStress {
            epsilon: 0.3,
            n: 4.0,
        }));
    }
    let mut s = GpdSolver::new(&spec, 1.0, &cfg, &fx, 1).unwrap();
    let k: f64 = 1e7 / (3.0 * (1.0 - 2.0 * 0.3975));
    let v0 = 0.059 * k.sqrt();
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            p.vel[i].x = if p.pos[i].x < 0.0 { v0 } else { -v0 };
        }
    }
    let mut b = Boundary::default();
    let mut t = 0.0;
    let mut dmin = f64::INFINITY;
    let sep = |s: &GpdSolver| {
        let p = s.particles();
        let (mut l, mut r, mut nl, mut nr) = (0.0, 0.0, 0, 0);
        for i in 0..p.len() {
            if p.pos0[i].x < 0.0 {
                l += p.pos[i].x;
                nl += 1;
            } else {
                r += p.pos[i].x;
                nr += 1;
            }
        }
        r / nr as f64 - l / nl as f64
    };
    let s0 = sep(&s);
    let mut smin = s0;
    let mut k_step = 0;
    while t < t_end {
        let dt = s.stable_dt();
        s.step(dt, &mut b);
        t += dt;
        k_step += 1;
        if k_step % 20 == 0 {
            dmin = dmin.min(s.min_pair_distance_over_dx());
            smin = smin.min(sep(&s));
        }
    }
    let rebound = sep(&s) > smin + 0.25 * (s0 - smin);
    (s.fragments(1.8), dmin, rebound)
}

#[test]
fn colliding_rings_artificial_stress_prevents_clumping() {
    let dx = 2e-3;
    let t_end = 1.2e-3;
    let (fa, da, ra) = rings(dx, true, t_end);
    let (fb, db, rb) = rings(dx, false, t_end);
    println!("rings dx={dx}: with artificial stress: fragments {fa}, min pair distance {da:.3} dx, rebound {ra}");
    println!("rings dx={dx}: without:                fragments {fb}, min pair distance {db:.3} dx, rebound {rb}");
    assert!(ra, "rings must rebound");
    assert_eq!(fa, 2, "with artificial stress each ring stays one piece");
    assert!(db < da, "without artificial stress particles clump closer");
}

#[test]
#[ignore]
fn colliding_rings_fine() {
    let (fa, da, ra) = rings(5e-4, true, 1.2e-3);
    let (fb, db, rb) = rings(5e-4, false, 1.2e-3);
    println!("rings dx=5e-4 with AS: fragments {fa}, dmin {da:.3}, rebound {ra}; without: {fb}, {db:.3}, {rb}");
}

/// An effect owned by another method (a type GPD does not register).
#[derive(Debug)]
struct OtherMethods;

impl EffectParams for OtherMethods {
    fn name(&self) -> &'static str {
        "OtherMethods"
    }
    fn kind(&self) -> saxum_core::EffectKind<'_> {
        saxum_core::EffectKind::Method(self)
    }
}

#[test]
fn effects_of_other_methods_are_rejected_by_name() {
    let spec = box_lattice([3, 3, 3], 0.01, Vec3::zeros());
    let cfg = elastic(1e9, 0.25);
    let e = GpdSolver::new(&spec, 2000.0, &cfg, &[ef(OtherMethods)], 1)
        .err()
        .unwrap();
    assert_eq!(e, GpdError::UnsupportedEffect("OtherMethods"));
    assert!(
        e.to_string()
            .contains("effect OtherMethods does not apply to the gpd method"),
        "{e}"
    );
    assert!(!saxum_gpd::effects::accepts(&OtherMethods));
    assert!(saxum_gpd::effects::accepts(&KernelCorrection));
    assert!(saxum_gpd::effects::accepts(&ViscousDamping { ratio: 0.1 }));
}

#[test]
fn energy_is_conserved_without_damping() {
    let spec = box_lattice([12, 4, 4], 0.01, Vec3::zeros());
    let cfg = elastic(1e9, 0.25);
    let mut s = GpdSolver::new(&spec, 2000.0, &cfg, &[ef(KernelCorrection)], 1).unwrap();
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            p.vel[i].x = 1e-3 * (PI * p.pos[i].x / 0.12).cos();
        }
    }
    let e0 = s.energies().kinetic;
    let mut b = Boundary::default();
    let dt = s.stable_dt();
    let mut worst: f64 = 0.0;
    for _ in 0..600 {
        s.step(dt, &mut b);
        let e = s.energies();
        worst = worst.max(((e.kinetic + e.strain) / e0 - 1.0).abs());
    }
    println!("energy drift over 600 steps: {:.3}%", 100.0 * worst);
    assert!(worst < 0.05);
    assert!(s.particles().momentum().norm() < 1e-12);
}
