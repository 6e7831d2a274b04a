//! Uniaxial compression smoke test: a small hand-built random specimen (jittered cubic
//! lattice, Rmax/Rmin = 2, flat ends tangent to the platens) between two rigid frictionless
//! walls of the `Boundary`, Table 2 micro-parameters, Rotation + local damping 0.4. It must
//! load to a peak, soften, and break bonds, mostly in tension.

mod common;
use common::*;
use saxum_core::crack::CrackCounts;
use saxum_core::effect::entry as ef;
use saxum_core::{Boundary, Side, Solver, Vec3, Wall};
use saxum_dem::config::Interaction;
use saxum_dem::effects::{LocalDamping, Rotation};
use saxum_dem::DemSolver;

#[test]
fn uniaxial_smoke_peaks_and_cracks_mostly_tensile() {
    let (nx, ny, nz) = (7, 14, 7);
    let a = 1.0 / nx as f64;
    let mut sp = jittered_lattice(nx, ny, nz, a, 0.1);
    // Flat ends: the end layers are tangent to the platen planes y = −a/2 and y = (ny − ½)a.
    let (ylo, yhi) = (-0.5 * a, (ny as f64 - 0.5) * a);
    for (c, r) in sp.centers.iter_mut().zip(&sp.radii) {
        let layer = (c.y / a).round() as usize;
        if layer == 0 {
            c.y = ylo + r;
        } else if layer == ny - 1 {
            c.y = yhi - r;
        }
    }
    // Compacted-like contacts: shrink radii so no pair overlaps by more than 0.2% of its
    // distance (as the project's packer leaves them).
    let n = sp.radii.len();
    for i in 0..n {
        for j in 0..n {
            if i != j {
                let d = (sp.centers[i] - sp.centers[j]).norm();
                let lim = d * 1.002 - sp.radii[j];
                if sp.radii[i] > lim {
                    sp.radii[i] = lim.max(0.2 * a);
                }
            }
        }
    }
    sp.bbox_min = Vec3::new(-0.5 * a, ylo, -0.5 * a);
    sp.bbox_max = Vec3::new((nx as f64 - 0.5) * a, yhi, (nz as f64 - 0.5) * a);
    let cfg = table2(Interaction::Coordination(10.0));
    let effects = [
        ef(Rotation),
        ef(LocalDamping {
            lambda: 0.4,
            form: Default::default(),
        }),
    ];
    let mut s = DemSolver::new(&sp, 3000.0, &cfg, &effects, 1).unwrap();
    println!(
        "{} spheres, {} bonds, gamma {:.4}, N {:.3}, porosity {:.3}",
        s.particles().len(),
        s.bonds_initial(),
        s.gamma(),
        s.coordination(),
        s.porosity()
    );
    assert!(s.coordination() >= 10.0);
    let v = 0.05;
    let mut b = Boundary::default();
    let mut lo = Wall::new(1, Side::Low, ylo);
    lo.vel = v;
    let mut hi = Wall::new(1, Side::High, yhi);
    hi.vel = -v;
    b.walls = vec![lo, hi];
    let dt = s.stable_dt();
    println!(
        "dt {dt:.4e}, pwave {:.4e}, stiffness {:.4e}",
        saxum_core::integrate::pwave_dt(&s.particles().radius, 3000.0, 16e9, cfg.timestep_safety),
        s.stiffness_dt()
    );
    let h0 = yhi - ylo;
    let area = nx as f64 * a * nz as f64 * a;
    let (mut peak, mut peak_strain, mut cracks_at_peak) = (0.0f64, 0.0, 0usize);
    let mut strain = 0.0;
    let mut last = 0.0;
    for k in 0..400_000 {
        s.step(dt, &mut b);
        b.advance(dt);
        let stress = 0.5 * (b.walls[0].normal_load() + b.walls[1].normal_load()) / area;
        strain = (h0 - (b.walls[1].pos - b.walls[0].pos)) / h0;
        last = stress;
        if stress > peak {
            peak = stress;
            peak_strain = strain;
            cracks_at_peak = s.cracks().len();
        }
        if (peak > 0.0 && stress < 0.5 * peak) || strain > 0.03 {
            break;
        }
        if k % 20_000 == 0 {
            println!(
                "step {k}: strain {strain:.5}, stress {:.2} MPa, cracks {}",
                stress / 1e6,
                s.cracks().len()
            );
        }
    }
    let c = CrackCounts::of(s.cracks());
    println!(
        "peak {:.2} MPa at strain {:.5}; E_secant(peak/2) ~ {:.2} GPa; final stress {:.2} MPa at \
         strain {strain:.5}; cracks {} (tensile {}, shear {}), {} before the peak; steps {}",
        peak / 1e6,
        peak_strain,
        peak / peak_strain / 1e9,
        last / 1e6,
        c.total(),
        c.tensile,
        c.shear,
        cracks_at_peak,
        s.steps()
    );
    println!("{}", s.timers().report());
    assert!(peak > 5e6, "peak {peak}");
    assert!(last < 0.5 * peak, "no post-peak softening");
    assert!(c.total() > 50);
    assert!(c.tensile > c.shear, "mostly tensile cracks");
}
