//! Written-out 3×3 products of the pair loops: the same operations in the same order as
//! nalgebra's, without its generic loops.

use saxum_core::{Mat3, Vec3};

/// `m · v`, written out: the same operations in the same order as nalgebra's product
/// (`Σ_c m_rc v_c` from c = 0), without its generic loops.
#[inline(always)]
pub(super) fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    let c = &m.data.0;
    Vec3::new(
        c[0][0] * v.x + c[1][0] * v.y + c[2][0] * v.z,
        c[0][1] * v.x + c[1][1] * v.y + c[2][1] * v.z,
        c[0][2] * v.x + c[1][2] * v.y + c[2][2] * v.z,
    )
}

/// `m += a ⊗ b` (`m_rc += a_r b_c`), element by element.
#[inline(always)]
pub(super) fn add_outer(m: &mut Mat3, a: &Vec3, b: &Vec3) {
    let c = &mut m.data.0;
    for (col, bc) in c.iter_mut().zip([b.x, b.y, b.z]) {
        col[0] += a.x * bc;
        col[1] += a.y * bc;
        col[2] += a.z * bc;
    }
}
