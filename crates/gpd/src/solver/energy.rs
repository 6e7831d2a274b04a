//! The energy released by damage, accounted where the damage law acts (not as the remainder
//! of the balance), and the viscous dissipation of the wall-image pairs. (The pair terms of
//! the momentum pass book their own share: `terms.rs`.)
//!
//! ## Damage
//!
//! The stored energy density of a particle (as [`Solver::energies`](saxum_core::Solver)
//! sums it) is e(d) = p_n·p̃/(2K) + (1 − d)·S̃:S̃/(4G), with p_n = p̃ for a closed crack under
//! compression (unilateral law, p̃ > 0) and (1 − d)·p̃ otherwise, p̃ and S̃ the effective
//! pressure and deviator. At fixed strain it falls with d at the rate
//! −∂e/∂d = [p̃²/(2K) unless closed] + S̃:S̃/(4G), so a damage increment Δd in a step releases
//! Δd·(−∂e/∂d)·V, evaluated at the end of the step. Only the growth of d releases energy
//! (d never decreases).

use super::GpdSolver;

impl GpdSolver {
    /// Adds the energy released by the damage growth of the step just taken to
    /// `st.fracture` (J), summed in slot order; remembers the damage for the next step.
    pub(super) fn account_damage(&mut self) {
        let st = &mut self.st;
        if st.dmg_prev.len() != st.mat.len() {
            st.dmg_prev = st.mat.iter().map(|m| m.d).collect();
            return;
        }
        let unilateral = self.law.unilateral;
        let mut released = 0.0;
        for (i, (m, d0)) in st.mat.iter().zip(st.dmg_prev.iter_mut()).enumerate() {
            if m.d > *d0 {
                let pr = &st.props[i];
                let vol = if unilateral && m.p > 0.0 {
                    0.0
                } else {
                    m.p * m.p / (2.0 * pr.bulk)
                };
                let dev = m.s.component_mul(&m.s).sum() / (4.0 * pr.shear);
                released += (m.d - *d0) * (vol + dev) * st.vol[i];
                *d0 = m.d;
            }
        }
        st.fracture += released;
    }

    /// Adds the power the artificial viscosity of the image pairs dissipated this step
    /// (`gpower`, from the image force pass; the pairs of a wall that let go are 0) times
    /// `dt` to `st.viscosity` (J), summed in image-pair order.
    pub(super) fn account_image_viscosity(&mut self, dt: f64) {
        if !self.gpower.is_empty() {
            self.st.viscosity += self.gpower.iter().sum::<f64>() * dt;
        }
    }
}
