// Shared bench specimen of the GPD benches: a 20³ simple-cubic lattice (dx = 5 mm) with the
// nonlinear unified criterion, damage and Weibull heterogeneity (m = 3, strength and modulus).
#![allow(missing_docs)]
use saxum_core::specimen::Specimen;
use saxum_core::Vec3;
use saxum_gpd::config::{CriterionConfig, GpdConfig, KernelKind, WeibullConfig};

/// The lattice cube (20 particles per edge, spacing `dx`), its edge count and spacing, and
/// the GPD configuration of the benches.
pub fn cube() -> (Specimen, GpdConfig, usize, f64) {
    let (n, dx) = (20usize, 0.005);
    let mut ctr = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                ctr.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let m = ctr.len();
    let spec = Specimen {
        centers: ctr,
        radii: vec![0.5 * dx; m],
        shape: None,
        bbox_min: Vec3::zeros(),
        bbox_max: Vec3::repeat(n as f64 * dx),
        lattice_spacing: Some(dx),
    };
    let cfg = GpdConfig {
        young: 10e9,
        poisson: 0.25,
        kernel: KernelKind::CubicSpline,
        h_over_dx: 1.3,
        courant: 0.25,
        criterion: Some(CriterionConfig::NonlinearUnified {
            sigma_c: 100e6,
            m: 10.0,
            s: 1.0,
            b: 0.5,
            tensile_strength: 8e6,
        }),
        damage: Default::default(),
        heterogeneity: Some(WeibullConfig {
            m: 3.0,
            strength: true,
            modulus: true,
            normalize_mean: false,
        }),
        boundary: Default::default(),
        dimension: 3,
        gradient_refresh: 0.0,
        auto_correction: true,
        momentum: Default::default(),
        residual_refresh: 1e-3,
    };
    (spec, cfg, n, dx)
}
