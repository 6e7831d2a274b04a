//! Per-particle strain from particle displacements (REFERENCE §2).
//!
//! ## Rule
//! For particle i with reference position x_i and displacement u_i, the neighbours j are the
//! other particles within `radius` of x_i in the reference frame (k-d tree, core
//! [`PointIndex`]). The displacement gradient G minimises the weighted least-squares misfit
//!
//! Σ_j w_j |(u_j − u_i) − G (x_j − x_i)|²,  so  G = (Σ w Δu Δxᵀ)(Σ w Δx Δxᵀ)⁻¹,
//!
//! which reproduces any affine field exactly. Weights ([`Weight`]): uniform, Gaussian
//! exp(−r²/(2(ℓ·radius)²)) or 1/r². This is the least-squares "best-fit" gradient used in DEM
//! post-processing (e.g. Cundall & Strack-style averaging; Yade uses a tessellation instead,
//! REFERENCE §2).
//!
//! A particle is marked invalid (`valid == false`, tensor fields NaN) when it has fewer than
//! `min_neighbours` neighbours or when Σ w Δx Δxᵀ is degenerate (smallest / largest eigenvalue
//! below `1 / max_condition`), e.g. neighbours on one plane.
//!
//! Non-finite input never panics: a particle whose reference position or displacement is
//! not finite (NaN, ±inf) or whose reference coordinates exceed [`MAX_COORD`] in magnitude is
//! left out of the neighbour index, is nobody's neighbour and is itself invalid; coincident
//! reference positions (zero distance) are skipped as neighbours.
//!
//! ## Conventions
//! The strain tensor is the small strain in **rock convention, shortening positive**:
//! ε = −sym(G). Volumetric strain εv = tr ε (compaction positive, as in `curve.csv`), the
//! deviatoric invariant ε_dev = sqrt(2/3 e:e) with e the deviator (core
//! [`saxum_core::stress::deviatoric_strain`]); ε_dev does not depend on the sign convention.
//!
//! Incremental fields ([`incremental_strain`]) use the displacement between frame A and frame
//! B (positions in the same, original-id, order) with the neighbourhoods of frame A.

use rayon::prelude::*;
use saxum_core::kdtree::PointIndex;
use saxum_core::stress::{deviatoric_strain, sym};
use saxum_core::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// Neighbour weight of the least-squares fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Weight {
    /// w = 1.
    Uniform,
    /// w = exp(−r²/(2(ℓ·radius)²)) with ℓ the given fraction of the radius.
    Gaussian(f64),
    /// w = 1/r².
    InverseSquare,
}

/// Options of the strain fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StrainOptions {
    /// Neighbour radius (m), centre to centre, in the reference frame.
    pub radius: f64,
    /// Neighbour weight.
    pub weight: Weight,
    /// Minimum number of neighbours (default 6).
    pub min_neighbours: usize,
    /// Largest accepted condition number of Σ w Δx Δxᵀ (default 1e6).
    pub max_condition: f64,
}

impl StrainOptions {
    /// Options with the given radius, Gaussian weights (ℓ = 0.5), 6 neighbours, condition 1e6.
    pub fn with_radius(radius: f64) -> Self {
        StrainOptions {
            radius,
            weight: Weight::Gaussian(0.5),
            min_neighbours: 6,
            max_condition: 1e6,
        }
    }

    /// Default options for particles of the given radii: neighbour radius 3 × mean radius.
    pub fn for_radii(radii: &[f64]) -> Self {
        let mean = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
        Self::with_radius(3.0 * mean)
    }
}

/// A per-particle strain field. Invalid particles hold NaN tensors and invariants.
#[derive(Debug, Clone, PartialEq)]
pub struct StrainField {
    /// Displacement gradient G = ∂u/∂x (continuum sign).
    pub grad: Vec<Mat3>,
    /// Small strain, shortening positive: ε = −sym(G).
    pub strain: Vec<Mat3>,
    /// Volumetric strain tr ε (compaction positive).
    pub volumetric: Vec<f64>,
    /// Deviatoric strain sqrt(2/3 e:e).
    pub deviatoric: Vec<f64>,
    /// Number of neighbours used.
    pub neighbours: Vec<u32>,
    /// False when the particle was skipped (too few or degenerate neighbours).
    pub valid: Vec<bool>,
}

impl StrainField {
    /// Number of valid particles.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|v| **v).count()
    }
}

/// Largest reference coordinate magnitude (m) a particle may have to enter the fit: beyond
/// it squared distances overflow.
pub const MAX_COORD: f64 = 1e150;

/// Whether particle data can enter the fit (finite, coordinates within [`MAX_COORD`]).
fn usable(x: &Vec3, u: &Vec3) -> bool {
    x.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORD) && u.iter().all(|c| c.is_finite())
}

/// Fits the displacement gradient of every particle from reference positions and
/// displacements (same order, same length). Particles with non-finite data are invalid
/// (module doc); the function never panics on the values.
pub fn displacement_gradient(
    reference: &[Vec3],
    disp: &[Vec3],
    opts: &StrainOptions,
) -> StrainField {
    assert_eq!(
        reference.len(),
        disp.len(),
        "positions and displacements differ in length"
    );
    // The index holds the usable particles only; `kept[k]` is the particle of index item k.
    let kept: Vec<usize> = (0..reference.len())
        .filter(|&i| usable(&reference[i], &disp[i]))
        .collect();
    let pts: Vec<Vec3> = kept.iter().map(|&i| reference[i]).collect();
    let index = PointIndex::new(&pts);
    let nan = Mat3::repeat(f64::NAN);
    let r = opts.radius;
    let res: Vec<(Mat3, u32, bool)> = (0..reference.len())
        .into_par_iter()
        .map(|i| {
            let xi = reference[i];
            let ui = disp[i];
            if !usable(&xi, &ui) || !r.is_finite() {
                return (nan, 0, false);
            }
            let mut a = Mat3::zeros();
            let mut b = Mat3::zeros();
            let mut n = 0u32;
            for j in index.within(&xi, r).into_iter().map(|k| kept[k]) {
                if j == i {
                    continue;
                }
                let dx = reference[j] - xi;
                let d2 = dx.norm_squared();
                if d2 <= 0.0 {
                    continue;
                }
                let w = match opts.weight {
                    Weight::Uniform => 1.0,
                    Weight::Gaussian(l) => {
                        let s = l * r;
                        (-d2 / (2.0 * s * s)).exp()
                    }
                    Weight::InverseSquare => 1.0 / d2,
                };
                let du = disp[j] - ui;
                a += w * dx * dx.transpose();
                b += w * du * dx.transpose();
                n += 1;
            }
            if (n as usize) < opts.min_neighbours {
                return (nan, n, false);
            }
            let ev = a.symmetric_eigenvalues();
            let (lo, hi) = (ev.min(), ev.max());
            if hi.is_nan() || hi <= 0.0 || lo * opts.max_condition < hi {
                return (nan, n, false);
            }
            match a.try_inverse() {
                Some(ai) => (b * ai, n, true),
                None => (nan, n, false),
            }
        })
        .collect();
    let mut f = StrainField {
        grad: Vec::with_capacity(res.len()),
        strain: Vec::with_capacity(res.len()),
        volumetric: Vec::with_capacity(res.len()),
        deviatoric: Vec::with_capacity(res.len()),
        neighbours: Vec::with_capacity(res.len()),
        valid: Vec::with_capacity(res.len()),
    };
    for (g, n, ok) in res {
        let e = -sym(&g);
        f.grad.push(g);
        f.strain.push(e);
        f.volumetric.push(if ok { e.trace() } else { f64::NAN });
        f.deviatoric
            .push(if ok { deviatoric_strain(&e) } else { f64::NAN });
        f.neighbours.push(n);
        f.valid.push(ok);
    }
    f
}

/// Incremental strain between two frames: displacement `pos_b − pos_a`, neighbourhoods of
/// frame A. Both slices in the same (original-id) order.
pub fn incremental_strain(pos_a: &[Vec3], pos_b: &[Vec3], opts: &StrainOptions) -> StrainField {
    assert_eq!(pos_a.len(), pos_b.len(), "frames differ in particle count");
    let disp: Vec<Vec3> = pos_a.iter().zip(pos_b).map(|(a, b)| b - a).collect();
    displacement_gradient(pos_a, &disp, opts)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic uniform numbers in [0, 1).
    pub(crate) struct Lcg(pub u64);
    impl Lcg {
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Random polydisperse-like cloud in a box (centres of spheres with R ∈ [r, 2r]).
    pub(crate) fn cloud(n: usize, size: [f64; 3], seed: u64) -> (Vec<Vec3>, Vec<f64>) {
        let mut g = Lcg(seed);
        let mut p = Vec::with_capacity(n);
        let mut r = Vec::with_capacity(n);
        let vol = size[0] * size[1] * size[2];
        let rmin = 0.5 * (vol / n as f64).cbrt() / 1.5;
        for _ in 0..n {
            p.push(Vec3::new(
                g.next() * size[0],
                g.next() * size[1],
                g.next() * size[2],
            ));
            r.push(rmin * (1.0 + g.next()));
        }
        (p, r)
    }

    #[test]
    fn affine_field_recovered_exactly() {
        let (pos, radii) = cloud(3000, [1.0, 2.0, 1.0], 7);
        let g = Mat3::new(1e-3, 2e-4, -3e-4, 5e-4, -2e-3, 1e-4, -1e-4, 3e-4, 7e-4);
        let c = Vec3::new(1e-3, -2e-3, 5e-4);
        let disp: Vec<Vec3> = pos.iter().map(|x| g * x + c).collect();
        for w in [
            Weight::Uniform,
            Weight::Gaussian(0.5),
            Weight::InverseSquare,
        ] {
            let mut o = StrainOptions::for_radii(&radii);
            o.weight = w;
            let f = displacement_gradient(&pos, &disp, &o);
            let (mut checked, mut interior_n) = (0, 0);
            for i in 0..pos.len() {
                let x = pos[i];
                let interior = x.x > o.radius
                    && x.x < 1.0 - o.radius
                    && x.y > o.radius
                    && x.y < 2.0 - o.radius
                    && x.z > o.radius
                    && x.z < 1.0 - o.radius;
                if interior {
                    interior_n += 1;
                }
                if interior && f.valid[i] {
                    assert!((f.grad[i] - g).amax() < 1e-10, "{}", (f.grad[i] - g).amax());
                    let e = -sym(&g);
                    assert!((f.volumetric[i] - e.trace()).abs() < 1e-10);
                    assert!((f.deviatoric[i] - deviatoric_strain(&e)).abs() < 1e-10);
                    checked += 1;
                }
            }
            // Uniform random points: a few interior ones have < 6 neighbours and are skipped.
            assert!(
                checked as f64 > 0.98 * interior_n as f64 && checked > 500,
                "{checked}/{interior_n}"
            );
        }
        // Incremental: frame B = frame A displaced affinely.
        let pos_b: Vec<Vec3> = pos.iter().zip(&disp).map(|(a, d)| a + d).collect();
        let f = incremental_strain(&pos, &pos_b, &StrainOptions::for_radii(&radii));
        assert!(f.valid_count() > 2500);
    }

    #[test]
    fn degenerate_neighbourhoods_are_marked() {
        // Points on a plane: the 3×3 moment matrix is singular.
        let pos: Vec<Vec3> = (0..100)
            .map(|k| Vec3::new((k % 10) as f64, (k / 10) as f64, 0.0))
            .collect();
        let disp = vec![Vec3::zeros(); 100];
        let f = displacement_gradient(&pos, &disp, &StrainOptions::with_radius(2.5));
        assert_eq!(f.valid_count(), 0);
        assert!(f.deviatoric[0].is_nan());
        // Isolated particle: too few neighbours.
        let f = displacement_gradient(
            &[Vec3::zeros()],
            &[Vec3::zeros()],
            &StrainOptions::with_radius(1.0),
        );
        assert!(!f.valid[0]);
    }

    /// A NaN position, an infinite displacement and two coincident particles (the state of
    /// a blown-up run) give invalid particles, never a panic; the others keep their fit.
    #[test]
    fn non_finite_and_coincident_particles_are_invalid_not_a_panic() {
        let (mut pos, radii) = cloud(800, [1.0, 1.0, 1.0], 3);
        let g = Mat3::identity() * 1e-3;
        let mut disp: Vec<Vec3> = pos.iter().map(|x| g * x).collect();
        pos[1] = pos[0];
        pos[2] = Vec3::new(f64::NAN, 0.5, 0.5);
        disp[3] = Vec3::new(f64::INFINITY, 0.0, 0.0);
        pos[4] = Vec3::repeat(1e300);
        let o = StrainOptions::for_radii(&radii);
        let f = displacement_gradient(&pos, &disp, &o);
        assert!(!f.valid[2] && !f.valid[3] && !f.valid[4]);
        assert!(f.valid_count() > 600, "{}", f.valid_count());
        for i in 0..pos.len() {
            if f.valid[i] {
                assert!(f.grad[i].iter().all(|x| x.is_finite()), "particle {i}");
            }
        }
        // Every position NaN (a whole frame after a blow-up).
        let nan = vec![Vec3::repeat(f64::NAN); 50];
        let f = incremental_strain(&nan, &pos[..50], &o);
        assert_eq!(f.valid_count(), 0);
        let f = incremental_strain(&pos[..50], &nan, &o);
        assert_eq!(f.valid_count(), 0);
    }
}
