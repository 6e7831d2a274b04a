//! The pair terms of the momentum pass, one type per effect: the pass is generic over a tuple
//! of terms ([`MomentumTerm`], as PySPH's equation groups: a pass is a tuple of equations),
//! each term written once and compiled into the pass only when its effect is listed. The empty
//! tuple `()` is the plain elastic pass.
//!
//! * [`Viscosity`] — Monaghan's artificial viscosity, `t_ij −= Π_ij·I` with
//!   `Π_ij = (−α c̄ μ_ij + β μ_ij²)/ρ̄_ij` when `v_ij·x_ij < 0`,
//!   `μ_ij = h v_ij·x_ij/(r_ij² + 0.01h²)` (h = h_ij on an irregular set; [`Viscosity::pi`],
//!   also used for the wall images);
//! * [`ArtStress`] — the Monaghan–Gray artificial stress `t_ij += f_ijⁿ(R_i + R_j)`, off
//!   across closed broken pairs.
//!
//! Each term also gives the power it takes from the particles ([`MomentumTerm::add`]),
//! for the energy account: a term `Δt_ij` adds the pair force `m_i m_j Δt_ij·∇_iW_ij` on i
//! and its opposite on j (`Δt_ij = Δt_ji`, `∇_jW_ji = −∇_iW_ij`), so it supplies the power
//! `Σ_i v_i·F_i = ½ Σ_ij m_i m_j v_ij·(Δt_ij ∇_iW_ij)` (every directed pair), and takes
//! its negative. The viscosity's share is its dissipation (≥ 0), the artificial stress's the
//! work done against it (either sign: it is not derived from the strain energy, so its work
//! is not in the strain energy and is accounted on its own).

use super::tensor::mat_vec;
use crate::state::Props;
use saxum_core::{Mat3, Vec3};

/// What a pair term reads: the particle state and the per-pair factors of the pass.
pub(super) struct PairCtx<'a> {
    pub pos: &'a [Vec3],
    pub vel: &'a [Vec3],
    pub props: &'a [Props],
    pub dens: &'a [f64],
    /// Artificial-stress tensors R_i (allocated with the artificial stress).
    pub ra: Option<&'a [Mat3]>,
    /// `f_ijⁿ` per pair slot (artificial stress).
    pub sf: &'a [f64],
    /// Smoothing length h (m) on a lattice.
    pub h: f64,
    /// Per-particle smoothing lengths h_i of an irregular set (empty on a lattice).
    pub hs: &'a [f64],
}

impl PairCtx<'_> {
    /// The pair's smoothing length: h, or h_ij = (h_i + h_j)/2 on an irregular set.
    #[inline(always)]
    pub fn h_pair(&self, i: usize, j: usize) -> f64 {
        pair_h(self.hs, self.h, i, j)
    }
}

/// h_ij = (h_i + h_j)/2 from the per-particle lengths `hs`, or `h` when `hs` is empty.
#[inline(always)]
pub(super) fn pair_h(hs: &[f64], h: f64, i: usize, j: usize) -> f64 {
    if hs.is_empty() {
        h
    } else {
        0.5 * (hs[i] + hs[j])
    }
}

/// Power taken from the particles by the pair terms, per kind: per unit m_i·m_j for one
/// directed pair ([`MomentumTerm::add`]), or summed (W) by the momentum pass.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct PairPower {
    /// Dissipated by the artificial viscosity.
    pub viscosity: f64,
    /// Taken by the artificial stress.
    pub art_stress: f64,
}

impl PairPower {
    /// Each kind scaled by `k`.
    #[inline(always)]
    pub fn scaled(self, k: f64) -> PairPower {
        PairPower {
            viscosity: self.viscosity * k,
            art_stress: self.art_stress * k,
        }
    }
}

impl std::ops::AddAssign for PairPower {
    #[inline(always)]
    fn add_assign(&mut self, o: PairPower) {
        self.viscosity += o.viscosity;
        self.art_stress += o.art_stress;
    }
}

/// The pair a term acts on: particles i and j, the pair slot, whether it is a closed broken
/// pair, and the kernel gradient `g` = ∇_iW_ij.
pub(super) struct Pair {
    pub i: usize,
    pub j: usize,
    pub slot: usize,
    pub broken: bool,
    pub g: Vec3,
}

/// A term of the pair tensor `t_ij` of the momentum sum `F_i = m_i Σ_j m_j t_ij·∇W_ij`
/// (`t_ij = C_i + C_j` before the terms).
pub(super) trait MomentumTerm: Sync {
    /// False only for the empty tuple (the pass then takes its plain elastic form).
    const ANY: bool = true;
    /// Adds the term `Δt_ij` to `t` for the pair `q`, and to `p` the power it takes from the
    /// particles per unit m_i·m_j, `−v_ij·(Δt_ij g)`; summed over every directed pair and
    /// halved, that is the power the term takes (module docs).
    fn add(&self, c: &PairCtx, q: &Pair, t: &mut Mat3, p: &mut PairPower);
}

impl MomentumTerm for () {
    const ANY: bool = false;
    #[inline(always)]
    fn add(&self, _: &PairCtx, _: &Pair, _: &mut Mat3, _: &mut PairPower) {}
}

impl<A: MomentumTerm, B: MomentumTerm> MomentumTerm for (A, B) {
    const ANY: bool = A::ANY || B::ANY;
    #[inline(always)]
    fn add(&self, c: &PairCtx, q: &Pair, t: &mut Mat3, p: &mut PairPower) {
        self.0.add(c, q, t, p);
        self.1.add(c, q, t, p);
    }
}

/// Monaghan's artificial viscosity (α, β).
#[derive(Debug, Clone, Copy)]
pub(super) struct Viscosity {
    pub alpha: f64,
    pub beta: f64,
}

impl Viscosity {
    /// Π_ij for the separation `xij` and relative velocity `vij` of a pair with P-wave speeds
    /// `cp` and densities `rho`; None for a separating pair (`v_ij·x_ij ≥ 0`).
    #[inline(always)]
    pub fn pi(&self, xij: Vec3, vij: Vec3, cp: (f64, f64), rho: (f64, f64), h: f64) -> Option<f64> {
        let vx = vij.dot(&xij);
        if vx < 0.0 {
            let mu = h * vx / (xij.norm_squared() + 0.01 * h * h);
            let cbar = 0.5 * (cp.0 + cp.1);
            let rbar = 0.5 * (rho.0 + rho.1);
            Some((-self.alpha * cbar * mu + self.beta * mu * mu) / rbar)
        } else {
            None
        }
    }
}

impl MomentumTerm for Viscosity {
    /// `t −= Π_ij·I`. The viscous force on i is −m_i Σ_j m_j Π_ij ∇_iW_ij, so the power taken
    /// from the particles is ½ Σ_ij m_i m_j Π_ij v_ij·∇_iW_ij ≥ 0 (Π_ij > 0 only on
    /// approaching pairs, where v_ij·∇_iW_ij > 0; Monaghan 1992, the dissipation of the
    /// viscous pressure).
    #[inline(always)]
    fn add(&self, c: &PairCtx, q: &Pair, t: &mut Mat3, p: &mut PairPower) {
        let (i, j) = (q.i, q.j);
        let xij = c.pos[i] - c.pos[j];
        let vij = c.vel[i] - c.vel[j];
        let cp = (c.props[i].cp, c.props[j].cp);
        if let Some(pi) = self.pi(xij, vij, cp, (c.dens[i], c.dens[j]), c.h_pair(i, j)) {
            // The diagonal only.
            for d in 0..3 {
                t[(d, d)] -= pi;
            }
            p.viscosity += pi * vij.dot(&q.g);
        }
    }
}

/// The Monaghan–Gray artificial stress.
#[derive(Debug, Clone, Copy)]
pub(super) struct ArtStress;

impl MomentumTerm for ArtStress {
    /// `t += f_ijⁿ(R_i + R_j)`, off across closed broken pairs; the power taken from the
    /// particles is ½ Σ_ij m_i m_j (−f_ijⁿ v_ij·(R_i + R_j)∇_iW_ij).
    #[inline(always)]
    fn add(&self, c: &PairCtx, q: &Pair, t: &mut Mat3, p: &mut PairPower) {
        if !q.broken {
            let (i, j) = (q.i, q.j);
            let ra =
                c.ra.expect("artificial-stress tensors are allocated with the effect");
            let r = (ra[i] + ra[j]) * c.sf[q.slot];
            *t += r;
            p.art_stress -= (c.vel[i] - c.vel[j]).dot(&mat_vec(&r, &q.g));
        }
    }
}
