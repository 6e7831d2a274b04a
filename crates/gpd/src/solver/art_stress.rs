//! Artificial stress (effect `ArtificialStress { epsilon, n }`; Monaghan 2000, Gray, Monaghan
//! & Swift 2001): R_i = Σ_k R̄_k e_k ⊗ e_k over the principal stresses σ̄_k of σ_i, with
//! R̄_k = −ε σ̄_k/ρ_i² for σ̄_k > 0 and 0 otherwise (R_i = 0 when no principal stress is
//! tensile). The momentum pass adds f_ijⁿ(R_i + R_j), not across the images nor across broken
//! pairs, and books the work done against it (`terms.rs`, `ArtStress`; the `artificial_stress`
//! column of `curve.csv`): the term is not derived from the strain energy.

use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::{stress, Mat3, Vec3};

impl GpdSolver {
    pub(super) fn art_stress_pass(&mut self) {
        let (Some(ra), Some((eps, _))) = (&mut self.rart, self.opts.art_stress) else {
            return;
        };
        let (sr, mat) = (&self.st.sig_rho2, &self.st.mat);
        ra.par_iter_mut().enumerate().for_each(|(i, r)| {
            let rho2 = mat[i].rho * mat[i].rho;
            let sig = sr[i] * rho2;
            let (vals, vecs) = stress::principal(&sig);
            if vals[0] <= 0.0 {
                *r = Mat3::zeros();
                return;
            }
            let mut d = Vec3::zeros();
            for k in 0..3 {
                if vals[k] > 0.0 {
                    d[k] = -eps * vals[k] / rho2;
                }
            }
            *r = vecs * Mat3::from_diagonal(&d) * vecs.transpose();
        });
    }
}
