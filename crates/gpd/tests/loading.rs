//! Elastic GPD specimens under the real loading controller (saxum-loading): moduli measured
//! from the platens as in a laboratory test (REFERENCE §2), and the servo of the triaxial
//! test.
mod common;
use common::*;
use saxum_core::effect::entry as ef;
use saxum_core::effects::ViscousDamping;
use saxum_core::scene::{Axis, LoadingConfig, Rate, ServoConfig};
use saxum_core::specimen::Specimen;
use saxum_core::{Solver, Vec3};
use saxum_gpd::config::GpdConfig;
use saxum_gpd::effects::KernelCorrection;
use saxum_gpd::GpdSolver;

const E: f64 = 1e9;
const NU: f64 = 0.25;
const RHO: f64 = 2000.0;

/// The loading tests' solver: kernel correction and viscous damping 0.5.
fn test(spec: &Specimen, cfg: &GpdConfig, loading: &LoadingConfig) -> Test {
    let fx = [ef(KernelCorrection), ef(ViscousDamping { ratio: 0.5 })];
    Test::new(spec, RHO, cfg, &fx, loading)
}

fn stable_dt(spec: &Specimen, cfg: &GpdConfig) -> f64 {
    GpdSolver::new(spec, RHO, cfg, &[ef(KernelCorrection)], 1)
        .unwrap()
        .stable_dt()
}

fn cube(n: usize) -> Specimen {
    box_lattice([n; 3], 0.01, Vec3::zeros())
}

/// Uniaxial compression (axis y, frictionless platens, lateral faces free): E and ν from the
/// secant between two rows at constant platen speed (removes the constant viscous offset).
fn uniaxial(n: usize, cfg: &GpdConfig) -> (f64, f64) {
    let spec = cube(n);
    // Strain rate: 1e-4 over 1500 steps, ramped over the first 300.
    let dt = stable_dt(&spec, cfg);
    let rate = 1e-4 / (1500.0 * dt);
    let mut t = test(
        &spec,
        cfg,
        &LoadingConfig::Uniaxial {
            axis: Axis::Y,
            rate: Rate::StrainRate(rate),
            ramp_time: 300.0 * dt,
            platen_friction: 0.0,
        },
    );
    let mut rows = Vec::new();
    for k in 0..1500 {
        t.step();
        if k == 900 || k == 1499 {
            rows.push(t.row());
        }
    }
    let (a, b) = (&rows[0], &rows[1]);
    let de = b.eps[0] - a.eps[0];
    let young = (b.sig[0] - a.sig[0]) / de;
    let nu = -0.5 * ((b.eps[1] - a.eps[1]) + (b.eps[2] - a.eps[2])) / de;
    assert!(b.sig[1].abs() < 1e-12 && b.eps[1] < 0.0);
    (young / E, nu / NU)
}

#[test]
fn uniaxial_platens_give_input_young_and_poisson() {
    let (re, rn) = uniaxial(6, &elastic(E, NU));
    println!("uniaxial 6^3 cube: E/E_in = {re:.4}, nu/nu_in = {rn:.4}");
    assert!((re - 1.0).abs() < 0.05, "E ratio {re}");
    assert!((rn - 1.0).abs() < 0.05, "nu ratio {rn}");
}

/// The mirror walls against the first (half-cell penalty) model, 6 and 8 layers.
#[test]
#[ignore]
fn wall_models_compared() {
    use saxum_gpd::config::GpdBoundaryConfig as B;
    for n in [6, 8] {
        for b in [B::Mirror { factor: 1.0 }, B::Penalty { factor: 1.0 }] {
            let mut cfg = elastic(E, NU);
            cfg.boundary = b.clone();
            let (re, rn) = uniaxial(n, &cfg);
            let rk = hydrostatic(n, &cfg).0;
            println!("n={n} {b:?}: E/E_in = {re:.4}, nu/nu_in = {rn:.4}, K/K_in = {rk:.4}");
        }
    }
}

fn hydrostatic(n: usize, cfg: &GpdConfig) -> (f64, bool) {
    let spec = cube(n);
    let p = 1e5;
    let mut t = test(
        &spec,
        cfg,
        &LoadingConfig::Hydrostatic {
            pressure: p,
            servo: ServoConfig::default(),
        },
    );
    let mut k = 0;
    while !(t.c.settled() && k > 1000) && k < 5000 {
        t.step();
        k += 1;
    }
    let r = t.row();
    let kb = E / (3.0 * (1.0 - 2.0 * NU));
    let mean = r.sig.iter().sum::<f64>() / 3.0;
    let ratio = mean / r.eps_v / kb;
    println!(
        "hydrostatic {n}^3 cube: {k} steps, sigma = {:?} Pa, eps_v = {:.4e}, K/K_in = {ratio:.4}",
        r.sig, r.eps_v
    );
    (ratio, t.c.settled())
}

/// Hydrostatic compression with six servo walls: K = p/ε_v once settled.
#[test]
fn hydrostatic_servo_gives_input_bulk_modulus() {
    let (ratio, settled) = hydrostatic(6, &elastic(E, NU));
    assert!(settled);
    assert!((ratio - 1.0).abs() < 0.05, "K ratio {ratio}");
}

/// Conventional triaxial: consolidation to σ3, then axial loading with the lateral servos
/// holding σ3.
#[test]
fn triaxial_servo_reaches_and_holds_confining_stress() {
    let spec = cube(6);
    let cfg = elastic(E, NU);
    let s3 = 1e5;
    let dt = stable_dt(&spec, &cfg);
    let rate = 2e-4 / (2000.0 * dt);
    let mut t = test(
        &spec,
        &cfg,
        &LoadingConfig::Triaxial {
            axis: Axis::Y,
            rate: Rate::StrainRate(rate),
            confining: s3,
            ramp_time: 200.0 * dt,
            servo: ServoConfig::default(),
            platen_friction: 0.0,
        },
    );
    let mut k = 0;
    while t.c.phase() == 0 && k < 5000 {
        t.step();
        k += 1;
    }
    let r0 = t.row();
    let reach = (0..3)
        .map(|i| (r0.sig[i] / s3 - 1.0).abs())
        .fold(0.0, f64::max);
    let mut hold: f64 = 0.0;
    let mut last = r0;
    for _ in 0..2000 {
        t.step();
        let r = t.row();
        hold = hold.max((r.sig[1] / s3 - 1.0).abs().max((r.sig[2] / s3 - 1.0).abs()));
        last = r;
    }
    println!(
        "triaxial 6^3 cube: consolidated after {k} steps (error {:.3}%), axial loading to \
         sigma1 - sigma3 = {:.3e} Pa, worst confining error {:.3}%",
        100.0 * reach,
        last.sig[0] - s3,
        100.0 * hold
    );
    assert!(t.c.phase() == 1);
    assert!(reach < 0.01, "consolidation error {reach}");
    assert!(last.sig[0] - s3 > 10.0 * s3 * 0.02);
    assert!(hold < 0.02, "confining error during axial loading {hold}");
}
