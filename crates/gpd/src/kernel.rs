//! SPH smoothing kernels with compact support `2h`.
//!
//! * **Cubic B-spline** (Monaghan & Lattanzio 1985), q = r/h:
//!   `W = σ_d/h^d · (1 − 1.5q² + 0.75q³)` for 0 ≤ q < 1, `σ_d/h^d · 0.25(2 − q)³` for
//!   1 ≤ q < 2, 0 beyond; σ_3 = 1/π (≡ 3/(2πh³) on the ⅔ − q² + q³/2 form of REFERENCE §3),
//!   σ_2 = 10/(7π).
//! * **Wendland C2** (Wendland 1995; Dehnen & Aly 2012 scaling to support 2h):
//!   `W = α_d (1 − q/2)⁴ (2q + 1)`, α_3 = 21/(16πh³), α_2 = 7/(4πh²).
//!
//! The gradient with respect to particle i is `∇_i W_ij = (dW/dr)(r_ij) · x_ij / r_ij`,
//! x_ij = x_i − x_j. `h = h_over_dx · dx` (REFERENCE §3: 1.2–1.5 dx).

use crate::config::KernelKind;
use saxum_core::Vec3;

/// A kernel of a given smoothing length and dimension (2 or 3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Kernel {
    /// Kernel family.
    pub kind: KernelKind,
    /// Smoothing length h (m).
    pub h: f64,
    /// Spatial dimension (2 or 3).
    pub dim: usize,
    inv_h: f64,
    norm: f64,
    /// σ_d (W = σ_d/h^d · f(q)).
    sigma: f64,
}

impl Kernel {
    /// A kernel of smoothing length `h` in `dim` dimensions.
    pub fn new(kind: KernelKind, h: f64, dim: usize) -> Self {
        assert!(dim == 2 || dim == 3, "dimension must be 2 or 3");
        let pi = std::f64::consts::PI;
        let c = match (kind, dim) {
            (KernelKind::CubicSpline, 3) => 1.0 / pi,
            (KernelKind::CubicSpline, _) => 10.0 / (7.0 * pi),
            (KernelKind::WendlandC2, 3) => 21.0 / (16.0 * pi),
            (KernelKind::WendlandC2, _) => 7.0 / (4.0 * pi),
        };
        Kernel {
            kind,
            h,
            dim,
            inv_h: 1.0 / h,
            norm: c / h.powi(dim as i32),
            sigma: c,
        }
    }

    /// The same family and dimension with smoothing length `h` (the pair kernel of an
    /// irregular particle set, h = h_ij).
    #[inline(always)]
    pub fn with_h(&self, h: f64) -> Kernel {
        Kernel {
            h,
            inv_h: 1.0 / h,
            norm: self.sigma / h.powi(self.dim as i32),
            ..*self
        }
    }

    /// Support radius 2h (m).
    #[inline]
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r).
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    self.norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
                } else {
                    let t = 2.0 - q;
                    self.norm * 0.25 * t * t * t
                }
            }
            KernelKind::WendlandC2 => {
                let t = 1.0 - 0.5 * q;
                self.norm * t * t * t * t * (2.0 * q + 1.0)
            }
        }
    }

    /// dW/dr (1/m^(d+1)); ≤ 0 on the support.
    #[inline]
    pub fn dw(&self, r: f64) -> f64 {
        r * self.dw_over_r(r)
    }

    /// `dW/dr / r` (so that ∇_iW_ij = x_ij·dw_over_r(r)) for r > 0: cubic spline inner part
    /// `c/h·(−3 + 9q/4)` (q = r/h), outer part `−¾c(2 − q)²/r`, Wendland C2
    /// `−5c/h·(1 − q/2)³`, 0 outside the support. Branch-free: both pieces of the cubic
    /// spline are evaluated and one is selected, so the pair pass's loop over neighbour
    /// candidates carries no data-dependent branch.
    #[inline(always)]
    pub fn dw_over_r(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        let c = self.norm * self.inv_h;
        let v = match self.kind {
            KernelKind::CubicSpline => {
                let inner = c * self.inv_h * (-3.0 + 2.25 * q);
                let t = 2.0 - q;
                let outer = -c * 0.75 * t * t / r;
                if q < 1.0 {
                    inner
                } else {
                    outer
                }
            }
            KernelKind::WendlandC2 => {
                let t = 1.0 - 0.5 * q;
                -c * self.inv_h * 5.0 * t * t * t
            }
        };
        if q < 2.0 {
            v
        } else {
            0.0
        }
    }

    /// ∇_i W_ij for x_ij = x_i − x_j.
    #[inline]
    pub fn grad(&self, xij: &Vec3) -> Vec3 {
        let r = xij.norm();
        if r <= 0.0 {
            return Vec3::zeros();
        }
        xij * self.dw_over_r(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate(k: &Kernel) -> f64 {
        // Midpoint rule over a lattice covering the support.
        let n = 60;
        let dx = 2.0 * k.support() / n as f64;
        let mut s = 0.0;
        for a in 0..n {
            for b in 0..n {
                let nz = if k.dim == 3 { n } else { 1 };
                for c in 0..nz {
                    let x = -k.support() + (a as f64 + 0.5) * dx;
                    let y = -k.support() + (b as f64 + 0.5) * dx;
                    let z = if k.dim == 3 {
                        -k.support() + (c as f64 + 0.5) * dx
                    } else {
                        0.0
                    };
                    s += k.w((x * x + y * y + z * z).sqrt());
                }
            }
        }
        s * dx.powi(k.dim as i32)
    }

    #[test]
    fn kernels_are_normalised_and_gradient_matches_w() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in [2, 3] {
                let k = Kernel::new(kind, 0.7, dim);
                let i = integrate(&k);
                assert!((i - 1.0).abs() < 2e-3, "{kind:?} {dim}D integral {i}");
                for r in [0.1, 0.5, 0.69, 0.71, 1.0, 1.3] {
                    let e = 1e-6;
                    let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                    assert!(
                        (fd - k.dw(r)).abs() < 1e-5 * k.norm.max(1.0),
                        "{kind:?} r={r}"
                    );
                }
                assert_eq!(k.w(1.4), 0.0);
                assert_eq!(k.dw(1.41), 0.0);
            }
        }
    }
}
