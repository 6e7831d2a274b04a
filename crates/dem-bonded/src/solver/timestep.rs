//! The stable time step.
//!
//! [`Solver::stable_dt`] is Yade's P-wave estimate `s·R_min·sqrt(ρ/Y)` (s =
//! `timestep_safety`), capped by a stiffness check ([`DemSolver::stiffness_dt`]): a
//! Gershgorin bound on the largest eigenvalue of the mass-normalised stiffness of the summed
//! bond and contact springs of each particle, including the spin rows when rotation is on.
//! With bonds longer than touching (γ_int ≈ 1.3–1.6) and small spheres bonded to large ones,
//! the lever arms make the spin modes stiffer than the translational ones, so the P-wave step
//! alone is not stable on these packings; the cap bounds the step by the stiffest mode
//! (measured: docs/validation.md).
//!
//! [`Solver::stable_dt`]: saxum_core::Solver::stable_dt

use super::DemSolver;
use crate::law::INTACT;
use saxum_core::integrate::pwave_dt;
use saxum_core::Vec3;

/// The stable time step is recomputed at least every this many steps (and after every
/// contact-list rebuild): it changes only as bonds break and contacts close, and its
/// O(interactions) evaluation would otherwise cost about half a force pass per step.
pub const DT_REFRESH_STEPS: u64 = 32;

impl DemSolver {
    /// The step of [`Solver::stable_dt`]: `min(P-wave step, stiffness step)`, cached for
    /// [`DT_REFRESH_STEPS`] steps or until the contact list is rebuilt or the particles are
    /// edited through `particles_mut`.
    ///
    /// [`Solver::stable_dt`]: saxum_core::Solver::stable_dt
    pub(super) fn cached_stable_dt(&self) -> f64 {
        if let Some((dt, at, rb)) = self.dt_cache.get() {
            if rb == self.rebuilds && self.steps < at + DT_REFRESH_STEPS {
                return dt;
            }
        }
        let p = &self.state.particles;
        let pw = pwave_dt(&p.radius, self.density, self.law.young, self.safety);
        let dt = pw.min(self.stiffness_dt());
        self.dt_cache.set(Some((dt, self.steps, self.rebuilds)));
        dt
    }

    /// The stiffness check of [`Solver::stable_dt`]: `2/sqrt(λ_G)`, where `λ_G` bounds the
    /// largest eigenvalue of the mass-normalised stiffness matrix of the intact bonds and
    /// compressed contacts by Gershgorin's theorem (row sums per particle; normal springs on
    /// the translational rows, shear springs coupling translations and, with rotation, spins
    /// through the lever arms). Kick–drift–kick is stable for `ω·dt < 2`, so this is a
    /// guaranteed-stable step of the linearised undamped system. It is never above the plain
    /// mass–spring limit `min sqrt(m_i/Σk_n)` by more than √2.
    ///
    /// [`Solver::stable_dt`]: saxum_core::Solver::stable_dt
    pub fn stiffness_dt(&self) -> f64 {
        let p = &self.state.particles;
        let rot = p.has_rotation();
        let n = p.len();
        let mut lam_u = vec![0.0f64; n];
        let mut lam_w = vec![0.0f64; n];
        self.for_each_inter(|a, b, state, f| {
            if !(state == INTACT || f != Vec3::zeros()) {
                return;
            }
            let (ra, rb) = (p.radius[a], p.radius[b]);
            let kn = self.law.kn(ra, rb);
            let ks = self.law.ratio * kn;
            let (sa, sb) = (p.mass[a].sqrt().recip(), p.mass[b].sqrt().recip());
            let kt = kn.max(ks);
            lam_u[a] += kt * sa * (sa + sb);
            lam_u[b] += kt * sb * (sa + sb);
            if rot {
                let d = (p.pos[b] - p.pos[a]).norm();
                let la = 0.5 * (d + ra - rb);
                let lb = d - la;
                let (ga, gb) = (la / p.inertia[a].sqrt(), lb / p.inertia[b].sqrt());
                lam_u[a] += ks * sa * (ga + gb);
                lam_u[b] += ks * sb * (ga + gb);
                lam_w[a] += ks * ga * (sa + sb + ga + gb);
                lam_w[b] += ks * gb * (sa + sb + ga + gb);
            }
        });
        let lam = lam_u
            .iter()
            .chain(lam_w.iter())
            .cloned()
            .fold(0.0f64, f64::max);
        if lam > 0.0 {
            2.0 / lam.sqrt()
        } else {
            f64::INFINITY
        }
    }
}
