//! Shared helpers: hand-built lattices and configs.
#![allow(dead_code, missing_docs)]
use saxum_core::specimen::Specimen;
use saxum_core::Vec3;
use saxum_gpd::config::{GpdConfig, KernelKind};

/// Simple-cubic lattice of nx × ny × nz particles of spacing dx, filling [lo, lo + n·dx].
pub fn box_lattice(n: [usize; 3], dx: f64, lo: Vec3) -> Specimen {
    let mut c = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                c.push(lo + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    from_centers(c, dx)
}

/// Square lattice in the z = 0 plane (2D).
pub fn rect_2d(nx: usize, ny: usize, dx: f64, lo: Vec3) -> Specimen {
    let mut c = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            c.push(lo + Vec3::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0));
        }
    }
    from_centers(c, dx)
}

pub fn from_centers(c: Vec<Vec3>, dx: f64) -> Specimen {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in &c {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let n = c.len();
    Specimen {
        centers: c,
        radii: vec![0.5 * dx; n],
        shape: None,
        bbox_min: lo - Vec3::repeat(0.5 * dx),
        bbox_max: hi + Vec3::repeat(0.5 * dx),
        lattice_spacing: Some(dx),
    }
}

pub fn elastic(young: f64, poisson: f64) -> GpdConfig {
    GpdConfig {
        young,
        poisson,
        kernel: KernelKind::CubicSpline,
        h_over_dx: 1.3,
        courant: 0.25,
        criterion: None,
        damage: Default::default(),
        heterogeneity: None,
        boundary: Default::default(),
        dimension: 3,
        gradient_refresh: 0.0,
        auto_correction: true,
    }
}

/// A compacted random packing of `count` spheres (radius ratio `ratio`) in a box of edges
/// `size`, from the project's packer.
pub fn packing(size: [f64; 3], count: usize, ratio: f64, seed: u64) -> Specimen {
    use saxum_core::specimen::{generate, Shape, SpecimenConfig};
    let cfg = SpecimenConfig::Packing {
        shape: Shape::Box { size },
        count,
        radius_ratio: ratio,
    };
    generate(&cfg, seed, std::path::Path::new(".")).expect("packing")
}
