//! Strength criteria, damage law, Weibull draws and thread-count independence.
mod common;
use common::*;
use saxum_core::effect::entry as ef;
use saxum_core::effects::ViscousDamping;
use saxum_core::{Boundary, Side, Solver, Vec3, Wall};
use saxum_gpd::config::{CriterionConfig, WeibullConfig};
use saxum_gpd::criterion::*;
use saxum_gpd::damage::*;
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;

/// A particle of modulus `young`, strength factor 1 and size 1 cm.
fn site(young: f64) -> Site {
    Site {
        young,
        strength: 1.0,
        size: 0.01,
    }
}

fn lcg(s: &mut u64) -> f64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*s >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn unified_max_equals_yu_piecewise_on_random_states() {
    let mut seed = 42u64;
    for _ in 0..10_000 {
        let mut v = [
            lcg(&mut seed) * 300.0 - 50.0,
            lcg(&mut seed) * 300.0 - 50.0,
            lcg(&mut seed) * 300.0 - 50.0,
        ];
        v.sort_by(|a, b| b.total_cmp(a));
        let k = 1.0 + 5.0 * lcg(&mut seed);
        let b = lcg(&mut seed);
        let (f1, f2) = unified_f(v, k, b);
        assert!((f1.max(f2) - yu_piecewise(v, k, b)).abs() < 1e-9);
    }
}

#[test]
fn b0_is_mohr_coulomb_and_hoek_brown_b1_twin_shear() {
    let mc = MohrCoulomb::new(10e6, 30.0, 1e6);
    let lu = LinearUnified {
        sigma_c: mc.sigma_c,
        k: mc.k,
        b: 0.0,
        tensile: 1e6,
    };
    let ts = LinearUnified { b: 1.0, ..lu };
    for (s2, s3) in [(5e6, 1e6), (40e6, 2e6), (80e6, 20e6)] {
        assert!((lu.strength(s2, s3, 1.0) - mc.strength(s2, s3, 1.0)).abs() < 1e-6);
        // Twin shear: σ1 = min(σc + k(σ2+σ3)/2, 2(σc + kσ3) − σ2).
        let tw = (mc.sigma_c + mc.k * (s2 + s3) / 2.0).min(2.0 * (mc.sigma_c + mc.k * s3) - s2);
        assert!((ts.strength(s2, s3, 1.0) - tw).abs() < 1e-6);
        // Nonlinear b = 0: Hoek–Brown σ1 = σ3 + sqrt(mσcσ3 + sσc²).
        let hb = NonlinearUnified {
            sigma_c: 100e6,
            m: 10.0,
            s: 1.0,
            b: 0.0,
            tensile: 5e6,
        };
        let want = s3 + (10.0 * 100e6 * s3 + 1e16f64).sqrt();
        assert!((hb.strength(s2, s3, 1.0) - want).abs() < 1e-3);
    }
    // MC σc = 2c cos φ/(1 − sin φ) = 2c sqrt(k).
    assert!((mc.sigma_c - 2.0 * 10e6 * mc.k.sqrt()).abs() < 1.0);
}

#[test]
fn sigma2_dependence_rises_then_falls_for_b_positive() {
    let s3 = 20.0;
    for b in [0.0, 0.5, 1.0] {
        let c = NonlinearUnified {
            sigma_c: 150.0,
            m: 8.0,
            s: 1.0,
            b,
            tensile: 5.0,
        };
        let l = LinearUnified {
            sigma_c: 150.0,
            k: 3.0,
            b,
            tensile: 5.0,
        };
        for crit in [&c as &dyn StrengthCriterion, &l] {
            let curve: Vec<f64> = (0..=60)
                .map(|k| crit.strength(s3 + 5.0 * k as f64, s3, 1.0))
                .collect();
            let (imax, &vmax) = curve
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap();
            if b == 0.0 {
                assert!(
                    curve.iter().all(|v| (v - curve[0]).abs() < 1e-9),
                    "flat at b = 0"
                );
            } else {
                assert!(imax > 0 && imax < 60, "{} b={b}: peak inside", crit.name());
                assert!(vmax > curve[0] + 1.0 && vmax > curve[60] + 1.0);
            }
        }
    }
}

/// One particle pulled in uniaxial tension through the damage law: its nominal stress
/// (1 − D)·E·ε follows the prescribed softening curve, with no jump at the threshold for the
/// linear law and the RFPA drop to λ·σt for the default.
#[test]
fn linear_softening_sheds_the_load_over_the_softening_strain() {
    let (young, nu, ft, lam, kappa) = (10e9, 0.25, 2e6, 0.3, 3.0);
    let crit = MohrCoulomb::new(20e6, 30.0, ft);
    let law = |softening: f64| DamageLaw {
        residual: lam,
        ultimate: 5.0,
        crack_damage: 0.95,
        unilateral: true,
        softening,
        crack_band: None,
    };
    let eps_t0 = ft / young;
    // Nominal stress over σt at strain ratio r, driving the law along the path 0 → r.
    let response = |soft: f64, r_end: f64| -> f64 {
        let l = law(soft);
        let (mut d, mut e0) = (0.0, 0.0);
        let n = 2000;
        for k in 1..=n {
            let eps = eps_t0 * r_end * k as f64 / n as f64;
            // Effective (undamaged-configuration) principal stresses, compression positive.
            let s = [0.0, 0.0, -young * eps];
            d = l.update(d, s, site(young), nu, &crit, &mut e0).0;
        }
        (1.0 - d) * young * eps_t0 * r_end / ft
    };
    // Linear: peak at r = 1, linear fall to λ at r = κ, λ beyond (until η).
    for &(r, want) in &[
        (0.5, 0.5),
        (1.0, 1.0),
        (1.001, 1.0 - (1.0 - lam) * 0.001 / (kappa - 1.0)),
        (2.0, 1.0 - (1.0 - lam) * 0.5),
        (3.0, lam),
        (4.0, lam),
    ] {
        let got = response(kappa, r);
        assert!(
            (got - want).abs() < 1e-9,
            "linear, r = {r}: {got} vs {want}"
        );
    }
    // Drop (default): λ right after the threshold.
    assert!((response(1.0, 1.001) - lam).abs() < 1e-9);
    assert!((response(1.0, 2.0) - lam).abs() < 1e-9);
    // Beyond η both laws are fully damaged.
    assert_eq!(response(kappa, 5.5), 0.0);
    assert_eq!(response(1.0, 5.5), 0.0);
    // The function itself: continuous at r = 1 and equal to the drop law from r = κ on.
    assert_eq!(linear_softening_damage(1.0, lam, kappa), 0.0);
    assert!(
        linear_softening_damage(1.0 + 1e-9, lam, kappa) < 2e-9,
        "D = 1 − g/r ≈ (1 + (1 − λ)/(κ − 1))·δ"
    );
    for &r in &[3.0, 3.5, 4.9] {
        let drop = tensile_damage(r, lam, 5.0);
        assert!((linear_softening_damage(r, lam, kappa) - drop).abs() < 1e-15);
    }
    // The shear branch softens the same way in its strain ratio ε1/εc0.
    let ms = MohrCoulomb::new(5e6, 30.0, 1e9); // UCS = 2c·cos φ/(1 − sin φ) ≈ 17.3 MPa
    let l = law(kappa);
    let (mut d, mut e0) = (0.0, 0.0);
    let mut first = None;
    for k in 0..400 {
        let s1 = 15e6 + k as f64 * 0.1e6;
        let (dn, _) = l.update(d, [s1, 0.0, 0.0], site(young), nu, &ms, &mut e0);
        if e0 > 0.0 && first.is_none() {
            // The threshold step: εc0 recorded, no damage yet (the drop law gives 1 − λ).
            first = Some(s1);
            assert_eq!(dn, 0.0, "shear damage jumps to {dn} at the threshold");
        }
        d = dn;
    }
    let s0 = first.expect("shear branch reached");
    let r = (15e6 + 399.0 * 0.1e6) / s0;
    let want = 1.0 - (1.0 - (1.0 - lam) * (r - 1.0) / (kappa - 1.0)).max(lam) / r;
    assert!((d - want).abs() < 1e-12, "shear: {d} vs {want}");
}

#[test]
fn damage_law_branches_and_monotone() {
    assert_eq!(tensile_damage(0.9, 0.1, 5.0), 0.0);
    assert!((tensile_damage(1.0, 0.1, 5.0) - 0.9).abs() < 1e-12);
    assert_eq!(tensile_damage(5.0, 0.1, 5.0), 1.0);
    assert!((shear_damage(1e-3, 2e-3, 0.1) - 0.95).abs() < 1e-12);
    let law = DamageLaw {
        residual: 0.1,
        ultimate: 5.0,
        crack_damage: 0.95,
        unilateral: true,
        softening: 1.0,
        crack_band: None,
    };
    let crit = MohrCoulomb::new(10e6, 30.0, 2e6);
    let (mut d, mut e0) = (0.0, 0.0);
    let mut last = 0.0;
    // Increasing then decreasing load: damage never decreases.
    for k in (0..100).chain((0..100).rev()) {
        let s1 = k as f64 * 1e6;
        let (dn, _) = law.update(d, [s1, 0.0, 0.0], site(10e9), 0.25, &crit, &mut e0);
        assert!(dn >= last);
        d = dn;
        last = dn;
    }
    assert!(d > 0.9);
}

fn cube_solver(seed: u64, het: bool, shuffle: bool) -> GpdSolver {
    let mut spec = box_lattice([6, 8, 6], 0.01, Vec3::zeros());
    if shuffle {
        spec.centers.reverse();
    }
    let mut cfg = elastic(10e9, 0.25);
    cfg.criterion = Some(CriterionConfig::NonlinearUnified {
        sigma_c: 60e6,
        m: 10.0,
        s: 1.0,
        b: 0.5,
        tensile_strength: 5e6,
    });
    if het {
        cfg.heterogeneity = Some(WeibullConfig {
            m: 3.0,
            strength: true,
            modulus: true,
            normalize_mean: false,
        });
    }
    let fx = [
        ef(KernelCorrection),
        ef(ArtificialViscosity {
            alpha: 0.5,
            beta: 0.0,
        }),
        ef(ViscousDamping { ratio: 0.2 }),
    ];
    GpdSolver::new(&spec, 2500.0, &cfg, &fx, seed).unwrap()
}

#[test]
fn weibull_draws_reproducible_and_independent_of_particle_order() {
    let a = cube_solver(7, true, false);
    let b = cube_solver(7, true, true);
    let c = cube_solver(8, true, false);
    let n = a.particles().len();
    // Same original id ↔ same draw, although the ids sit at other positions and slots.
    let pa = a.particles();
    let pb = b.particles();
    let mut diff = 0;
    for id in 0..n as u32 {
        let (sa, sb) = (pa.slot_of(id), pb.slot_of(id));
        assert_eq!(a.state().props[sa].young, b.state().props[sb].young);
        assert_eq!(a.state().props[sa].strength, b.state().props[sb].strength);
        if a.state().props[sa].young != c.state().props[c.particles().slot_of(id)].young {
            diff += 1;
        }
    }
    assert!(diff > n * 9 / 10, "another seed gives other draws");
    // Weibull mean (−ln(1−r))^(1/m) → Γ(1 + 1/m).
    let mean = a.state().props.iter().map(|p| p.strength).sum::<f64>() / n as f64;
    assert!(
        (mean - saxum_gpd::solver::gamma_1p(1.0 / 3.0)).abs() < 0.05,
        "mean {mean}"
    );
}

fn compress(s: &mut GpdSolver, steps: usize) -> (Boundary, Vec<Vec<f64>>) {
    let ly = 0.08;
    let mut b = Boundary {
        walls: vec![Wall::new(1, Side::Low, 0.0), Wall::new(1, Side::High, ly)],
        grips: vec![],
    };
    let dt = s.stable_dt();
    b.walls[1].vel = -0.02 * ly / (steps as f64 * dt);
    let mut hist = Vec::new();
    let mut d = Vec::new();
    for k in 0..steps {
        s.step(dt, &mut b);
        b.advance(dt);
        if k % 50 == 0 {
            s.damage(&mut d);
            hist.push(d.clone());
        }
    }
    (b, hist)
}

#[test]
fn compression_damages_monotonically_and_logs_cracks() {
    let mut s = cube_solver(3, true, false);
    let (_b, hist) = compress(&mut s, 3000);
    for w in hist.windows(2) {
        assert!(
            w[0].iter().zip(&w[1]).all(|(a, b)| b >= a),
            "damage decreased"
        );
    }
    let last = hist.last().unwrap();
    let damaged = last.iter().filter(|&&d| d > 0.0).count();
    let cr = s.cracks();
    let (t, sh) = (
        cr.iter()
            .filter(|c| c.mode == saxum_core::CrackMode::Tensile)
            .count(),
        cr.iter()
            .filter(|c| c.mode == saxum_core::CrackMode::Shear)
            .count(),
    );
    println!("compressed cube 6x8x6 to 2%: {damaged} damaged particles, {} crack pairs ({t} tensile, {sh} shear), intact {}/{}", cr.len(), s.stats().bonds_intact, s.stats().bonds_initial);
    assert!(damaged > 0);
    // One event per pair.
    let mut ids: Vec<[u32; 2]> = cr.iter().map(|c| c.ids).collect();
    ids.sort();
    let n = ids.len();
    ids.dedup();
    assert_eq!(ids.len(), n);
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = cube_solver(5, true, false);
            let (b, _) = compress(&mut s, 1200);
            let mut st = Vec::new();
            s.stress(&mut st);
            (
                s.particles().pos.clone(),
                st,
                b.walls[1].force,
                s.cracks().len(),
            )
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
    assert_eq!(a.3, b.3);
}
