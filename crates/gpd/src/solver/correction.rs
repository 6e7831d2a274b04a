//! Kernel-gradient correction (effect `KernelCorrection`, when listed): B_i =
//! (Σ_j V_j (x_j − x_i) ⊗ ∇_iW_ij)^(−T) over the active pairs and the image pairs (in 2D the
//! zz entry is set to 1 before the inversion); opening broken pairs are left out. Where the
//! moment matrix is degenerate (the neighbours of a particle nearly coplanar, as in a
//! fragment) B_i = I: on a lattice where |det| ≤ 1e-2, on an irregular set where its
//! condition number ‖A‖_F‖A⁻¹‖_F exceeds [`MAX_CONDITION`] (scale-free: a surface or corner
//! particle of a packing has a well-conditioned moment matrix of small determinant, since
//! its support is cut by the free faces, and its correction is exact for linear fields). L and continuity use B_i∇W; the momentum equation uses the
//! work-conjugate form Σ m_j (σ_i/ρ_i² B_i + σ_j/ρ_j² B_j)∇W, antisymmetric in i, j, so
//! momentum is conserved. The cross form ½(B_i + B_j)(σ_i + σ_j) is not used: it is unstable
//! at walls and too stiff.

use super::cracks::broken_open;
use super::images::{image_pos, unpack};
use super::tensor::add_outer;
use super::GpdSolver;
use rayon::prelude::*;
use saxum_core::Mat3;

/// Largest condition number ‖A‖_F‖A⁻¹‖_F of the moment matrix that an irregular set inverts
/// (3 for a full support).
pub(super) const MAX_CONDITION: f64 = 1e3;

impl GpdSolver {
    pub(super) fn correction_pass<const DMG: bool>(&mut self) {
        let Some(bm) = &mut self.bmat else { return };
        let p = &self.st.particles;
        let (pos, pos0) = (&p.pos, &p.pos0);
        let (vol, cracked) = (&self.st.vol, &self.st.cracked);
        let (slots, sstart) = (&self.slots, &self.sstart);
        let (gstart, gpair, ggrad, gwall) = (&self.gstart, &self.gpair, &self.ggrad, &self.gwall);
        let dim = self.st.dim;
        let irregular = self.irr.is_some();
        bm.par_iter_mut().enumerate().for_each(|(i, b)| {
            let mut a = Mat3::zeros();
            for sl in Self::active(slots, sstart, i) {
                let j = sl.j as usize;
                if DMG && broken_open(i, j, pos, pos0, cracked) {
                    continue;
                }
                let xji = pos[j] - pos[i];
                add_outer(&mut a, &(xji * vol[j]), &sl.g);
            }
            for k in gstart[i] as usize..gstart[i + 1] as usize {
                let (_, j, code) = gpair[k];
                let xji = image_pos(pos[j as usize], unpack(code), gwall) - pos[i];
                let j = j as usize;
                add_outer(&mut a, &(xji * vol[j]), &ggrad[k]);
            }
            if dim == 2 {
                a[(2, 2)] = 1.0;
            }
            *b = match a.try_inverse() {
                Some(inv) if !irregular && a.determinant().abs() > 1e-2 => inv.transpose(),
                Some(inv) if irregular && a.norm() * inv.norm() <= MAX_CONDITION => inv.transpose(),
                _ => Mat3::identity(),
            };
        });
    }
}
