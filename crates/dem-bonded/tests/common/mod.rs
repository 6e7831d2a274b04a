//! Hand-built specimens and parameters shared by the integration tests.
#![allow(dead_code)]

use saxum_core::specimen::Specimen;
use saxum_core::Vec3;
use saxum_dem::config::{DemConfig, Interaction};

/// A specimen from centres and radii, bounding box from the sphere surfaces.
pub fn specimen(centers: Vec<Vec3>, radii: Vec<f64>) -> Specimen {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for (c, r) in centers.iter().zip(&radii) {
        lo = lo.inf(&(c - Vec3::repeat(*r)));
        hi = hi.sup(&(c + Vec3::repeat(*r)));
    }
    Specimen {
        centers,
        radii,
        shape: None,
        bbox_min: lo,
        bbox_max: hi,
        lattice_spacing: None,
    }
}

/// Seed-001 Table 2 parameters with the given interaction rule.
pub fn table2(interaction: Interaction) -> DemConfig {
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

/// Uniform number in (0, 1) keyed by (tag, i, k).
pub fn u(tag: u64, i: usize, k: u64) -> f64 {
    saxum_core::rng::unit(42, tag, i as u64, k)
}

/// A jittered cubic lattice nx×ny×nz of spacing `a`, radii uniform in [0.3a, 0.6a]
/// (Rmax/Rmin = 2), jitter ±`jit`·a per coordinate.
pub fn jittered_lattice(nx: usize, ny: usize, nz: usize, a: f64, jit: f64) -> Specimen {
    let mut c = Vec::new();
    let mut r = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let id = c.len();
                let j3 = |m: u64| (u(1, id, m) - 0.5) * 2.0 * jit * a;
                c.push(Vec3::new(
                    i as f64 * a + j3(0),
                    j as f64 * a + j3(1),
                    k as f64 * a + j3(2),
                ));
                r.push(a * (0.3 + 0.3 * u(2, id, 0)));
            }
        }
    }
    specimen(c, r)
}
