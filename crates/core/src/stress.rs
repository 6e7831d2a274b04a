//! Stress sign conventions and principal stresses.
//!
//! Internally stress is **tension positive** (σ = −pI + S, the SPH and continuum convention).
//! Rock mechanics reports **compression positive** with σ1 ≥ σ2 ≥ σ3; [`to_rock`] converts at
//! the output boundary. Principal values come from nalgebra's symmetric eigen-solver (implicit
//! symmetric QR with Wilkinson shifts), which is robust for repeated eigenvalues.

use crate::Mat3;

/// Converts an internal (tension-positive) stress to compression positive.
#[inline]
pub fn to_rock(s: &Mat3) -> Mat3 {
    -s
}

/// Symmetric part of a matrix.
#[inline]
pub fn sym(m: &Mat3) -> Mat3 {
    0.5 * (m + m.transpose())
}

/// Principal values of a symmetric tensor in descending order, with unit eigenvectors as the
/// columns of the returned matrix (same order).
pub fn principal(s: &Mat3) -> ([f64; 3], Mat3) {
    let e = sym(s).symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let vals = [
        e.eigenvalues[idx[0]],
        e.eigenvalues[idx[1]],
        e.eigenvalues[idx[2]],
    ];
    let vecs = Mat3::from_columns(&[
        e.eigenvectors.column(idx[0]).into_owned(),
        e.eigenvectors.column(idx[1]).into_owned(),
        e.eigenvectors.column(idx[2]).into_owned(),
    ]);
    (vals, vecs)
}

/// Principal stresses σ1 ≥ σ2 ≥ σ3, compression positive, of an internal stress tensor.
pub fn rock_principal(s: &Mat3) -> [f64; 3] {
    principal(&to_rock(s)).0
}

/// Mean of the diagonal (tr/3).
#[inline]
pub fn mean(s: &Mat3) -> f64 {
    s.trace() / 3.0
}

/// Deviatoric part `s − tr(s)/3 I`.
#[inline]
pub fn deviator(s: &Mat3) -> Mat3 {
    s - Mat3::identity() * mean(s)
}

/// Von Mises equivalent stress sqrt(3/2 S:S).
pub fn von_mises(s: &Mat3) -> f64 {
    let d = deviator(s);
    (1.5 * d.component_mul(&d).sum()).sqrt()
}

/// Equivalent deviatoric strain sqrt(2/3 e:e) of a strain tensor (REFERENCE §2).
pub fn deviatoric_strain(e: &Mat3) -> f64 {
    let d = deviator(e);
    (2.0 / 3.0 * d.component_mul(&d).sum()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn principal_of_rotated_diagonal() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 0.7);
        let d = Mat3::from_diagonal(&nalgebra::Vector3::new(-5.0, 2.0, -1.0));
        let s = r.matrix() * d * r.matrix().transpose();
        let (v, vecs) = principal(&s);
        assert!((v[0] - 2.0).abs() < 1e-12 && (v[1] + 1.0).abs() < 1e-12);
        assert!((v[2] + 5.0).abs() < 1e-12);
        let back = vecs * Mat3::from_diagonal(&nalgebra::Vector3::from(v)) * vecs.transpose();
        assert!((back - s).norm() < 1e-10);
        // Compression positive: the −5 (tension-positive) becomes σ1 = 5.
        assert_eq!(rock_principal(&s)[0].round(), 5.0);
    }

    #[test]
    fn repeated_eigenvalues() {
        let s = Mat3::identity() * -3.0;
        assert_eq!(rock_principal(&s), [3.0, 3.0, 3.0]);
        assert!(von_mises(&s) < 1e-12);
    }
}
