//! The bonded DEM on a regular lattice specimen (equal spheres of radius spacing/2 from the
//! project's lattice generator): bond detection with the interaction range γ finds exactly
//! the lattice neighbours within γ·2R (the round-off of the generated centres does not drop
//! touching neighbours at γ = 1), the coordination is reported, and a small simple-cubic
//! cube loaded between two platens reaches a peak and fails.
use saxum_core::crack::CrackCounts;
use saxum_core::effect::entry as ef;
use saxum_core::specimen::{generate, LatticeKind, Shape, Specimen, SpecimenConfig};
use saxum_core::{Boundary, Side, Solver, Wall};
use saxum_dem::config::{DemConfig, Interaction};
use saxum_dem::effects::{LocalDamping, Rotation};
use saxum_dem::DemSolver;

fn lattice(kind: LatticeKind, size: [f64; 3], spacing: f64) -> Specimen {
    let cfg = SpecimenConfig::Lattice {
        shape: Shape::Box { size },
        kind,
        spacing,
    };
    generate(&cfg, 1, std::path::Path::new(".")).unwrap()
}

fn params(interaction: Interaction) -> DemConfig {
    DemConfig {
        young: 16e9,
        stiffness_ratio: 0.5,
        tensile_strength: 10e6,
        cohesion: 100e6,
        friction_deg: 1.0,
        residual_friction_deg: None,
        interaction,
        timestep_safety: 0.5,
        skin: 0.3,
        shear_increment: Default::default(),
    }
}

/// Simple cubic n³ at γ = 1: the 3n²(n − 1) face neighbours, N = 6(n − 1)/n; at γ = 1.5 the
/// face and edge diagonals (√2 < 1.5 < √3), at a Coordination(4) target every face pair (the tied shell is bonded whole).
#[test]
fn range_bonds_exactly_the_lattice_neighbours() {
    let n = 8usize;
    let sp = lattice(LatticeKind::SimpleCubic, [0.08; 3], 0.01);
    assert_eq!(sp.len(), n * n * n);
    let fx = [ef(Rotation)];
    let faces = 3 * n * n * (n - 1);
    let diagonals = 6 * n * (n - 1) * (n - 1);
    for (rule, want) in [
        (Interaction::Range(1.0), faces),
        (Interaction::Range(1.5), faces + diagonals),
        (Interaction::Coordination(4.0), faces),
    ] {
        let s = DemSolver::new(&sp, 2500.0, &params(rule), &fx, 1).unwrap();
        let st = s.stats();
        println!(
            "SC {n}^3, {rule:?}: {} bonds (want {want}), coordination {:.4}, gamma {:.6}",
            st.bonds_initial,
            st.coordination,
            s.gamma()
        );
        assert_eq!(st.bonds_initial, want, "{rule:?}");
        assert!((st.coordination - 2.0 * want as f64 / sp.len() as f64).abs() < 1e-12);
    }
    // HCP: 12 nearest neighbours in the bulk, all at distance spacing (γ = 1).
    let hcp = lattice(LatticeKind::Hcp, [0.06; 3], 0.01);
    let s = DemSolver::new(&hcp, 2500.0, &params(Interaction::Range(1.0)), &fx, 1).unwrap();
    let mut count = vec![0usize; hcp.len()];
    for i in 0..hcp.len() {
        for j in 0..hcp.len() {
            let d = (hcp.centers[i] - hcp.centers[j]).norm();
            if i != j && (d / 0.01 - 1.0).abs() < 1e-6 {
                count[i] += 1;
            }
        }
    }
    let want: usize = count.iter().sum::<usize>() / 2;
    println!(
        "HCP {} spheres, Range(1.0): {} bonds (want {want}), coordination {:.4}, bulk max {}",
        hcp.len(),
        s.stats().bonds_initial,
        s.stats().coordination,
        count.iter().max().unwrap()
    );
    assert_eq!(*count.iter().max().unwrap(), 12);
    assert_eq!(s.stats().bonds_initial, want);
}

/// Uniaxial compression of a 6 × 12 × 6 simple-cubic cube (γ = 1.5, face and edge bonds)
/// between two frictionless platens: it loads to a peak, softens below half of it and breaks
/// bonds.
#[test]
fn simple_cubic_lattice_fails_in_uniaxial_compression() {
    let a = 0.01;
    let sp = lattice(LatticeKind::SimpleCubic, [6.0 * a, 12.0 * a, 6.0 * a], a);
    let fx = [
        ef(Rotation),
        ef(LocalDamping {
            lambda: 0.4,
            form: Default::default(),
        }),
    ];
    let mut s = DemSolver::new(&sp, 3000.0, &params(Interaction::Range(1.5)), &fx, 1).unwrap();
    let (ylo, yhi) = (sp.bbox_min.y, sp.bbox_max.y);
    let v = 0.05;
    let mut lo = Wall::new(1, Side::Low, ylo);
    lo.vel = v;
    let mut hi = Wall::new(1, Side::High, yhi);
    hi.vel = -v;
    let mut b = Boundary {
        walls: vec![lo, hi],
        grips: vec![],
    };
    let dt = s.stable_dt();
    let (h0, area) = (yhi - ylo, 36.0 * a * a);
    let (mut peak, mut last, mut strain) = (0.0f64, 0.0, 0.0);
    for _ in 0..400_000 {
        s.step(dt, &mut b);
        b.advance(dt);
        let stress = 0.5 * (b.walls[0].normal_load() + b.walls[1].normal_load()) / area;
        strain = (h0 - (b.walls[1].pos - b.walls[0].pos)) / h0;
        last = stress;
        peak = peak.max(stress);
        if (peak > 0.0 && stress < 0.5 * peak) || strain > 0.05 {
            break;
        }
    }
    let c = CrackCounts::of(s.cracks());
    println!(
        "SC 6x12x6, gamma 1.5: {} bonds, coordination {:.3}; peak {:.2} MPa, final {:.2} MPa \
         at strain {strain:.5}; cracks {} (tensile {}, shear {}), {} steps",
        s.stats().bonds_initial,
        s.stats().coordination,
        peak / 1e6,
        last / 1e6,
        c.total(),
        c.tensile,
        c.shear,
        s.steps()
    );
    assert!(peak > 1e6, "peak {peak}");
    assert!(last < 0.5 * peak, "no post-peak softening");
    assert!(c.total() > 20);
}
