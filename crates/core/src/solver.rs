//! The `Solver` trait: what both particle methods implement, so the same specimen, the same
//! boundary conditions and the same analysis run under either.
//!
//! The order of the stages of one step is owned by [`crate::step`]; a solver's
//! [`Solver::step`] calls [`crate::step::step`] with its [`Stages`](crate::step::Stages).
//!
//! Stress returned by [`Solver::stress`] is the internal, **tension-positive** Cauchy stress
//! (Pa); convert with [`crate::stress::to_rock`] for output.

use crate::{Boundary, CrackEvent, Mat3, ParticleSet, StageTimers, Vec3};
use serde::{Deserialize, Serialize};

/// Energy account of a run (J), each term accounted by the solver where it arises (none is
/// the remainder of the others), so that the balance
///
/// W_platens + W_body = K + U + D_damping + D_friction + D_fracture + D_viscosity + W_AS
///
/// ([`Energies::dissipated`], [`crate::energy::BoundaryWork`] for W_platens; W_AS the work
/// of the artificial stress, [`Energies::artificial_stress`]) is a check of the solver, not
/// an identity. A term a method has no mechanism for stays 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// Kinetic energy, translational and rotational.
    pub kinetic: f64,
    /// Elastic energy stored in bonds, contacts or the continuum.
    pub strain: f64,
    /// Energy removed by damping so far (local and viscous damping).
    pub damped: f64,
    /// Energy dissipated by Coulomb slip so far (wall friction; contacts where the method
    /// tracks it).
    #[serde(default)]
    pub friction: f64,
    /// Elastic energy released by bond breakage or damage so far.
    #[serde(default)]
    pub fracture: f64,
    /// Energy dissipated by artificial viscosity so far.
    #[serde(default)]
    pub viscosity: f64,
    /// Work done by the particles against the artificial-stress pair forces so far (the
    /// energy those forces took from the particles; negative when they supplied energy). The
    /// artificial stress (Monaghan 2000) is a pair force not derived from the strain energy,
    /// so its work is a term of its own: not a dissipation (it can return energy), not in
    /// [`Energies::dissipated`].
    #[serde(default)]
    pub artificial_stress: f64,
    /// Work done on the particles by body forces (gravity, body force) so far.
    #[serde(default)]
    pub body_work: f64,
}

impl Energies {
    /// Total dissipated energy D = damping + friction + fracture + viscosity (J).
    pub fn dissipated(&self) -> f64 {
        self.damped + self.friction + self.fracture + self.viscosity
    }

    /// Every accounted term besides K and U: D + W_AS (J), the energy that left the
    /// kinetic and strain energy by an accounted route.
    pub fn accounted(&self) -> f64 {
        self.dissipated() + self.artificial_stress
    }
}

/// Sizes of a solver's interaction structures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// Number of particles.
    pub particles: usize,
    /// Bonds or bonded kernel pairs at setup.
    pub bonds_initial: usize,
    /// Bonds or pairs still intact.
    pub bonds_intact: usize,
    /// Frictional contacts (unbonded) currently active.
    pub contacts: usize,
    /// Pairs in the neighbour list.
    pub neighbour_pairs: usize,
    /// Mean coordination at setup (bonds per particle, 2·bonds/particles).
    pub coordination: f64,
}

/// A link between two particles for visualisation: slots and whether it is broken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// First particle slot.
    pub a: u32,
    /// Second particle slot.
    pub b: u32,
    /// True when the bond has broken (crack), false when intact.
    pub broken: bool,
}

/// A particle method that advances a specimen in time against a [`Boundary`].
pub trait Solver: Send {
    /// Method name (lower case, as in reports).
    fn method(&self) -> &'static str;
    /// The particles (internal slot order).
    fn particles(&self) -> &ParticleSet;
    /// Mutable particles, for setup (flags for grips, initial velocities).
    fn particles_mut(&mut self) -> &mut ParticleSet;
    /// Largest stable time step for the current state (s), including the method's safety factor.
    fn stable_dt(&self) -> f64;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// Advances one step of `dt` against `boundary`, writing the wall and grip measurements.
    fn step(&mut self, dt: f64, boundary: &mut Boundary);
    /// Per-particle Cauchy stress (Pa, tension positive), slot order.
    fn stress(&self, out: &mut Vec<Mat3>);
    /// Per-particle damage in [0, 1] (for a bonded method: the broken share of the initial bonds), slot order.
    fn damage(&self, out: &mut Vec<f64>);
    /// Per-particle volume used to average stress (m³), slot order.
    fn volumes(&self, out: &mut Vec<f64>) {
        let p = self.particles();
        out.clear();
        out.extend(
            p.radius
                .iter()
                .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r),
        );
    }
    /// Displacements from the reference configuration (m), slot order.
    fn displacements(&self, out: &mut Vec<Vec3>) {
        let p = self.particles();
        out.clear();
        out.extend(p.pos.iter().zip(&p.pos0).map(|(x, x0)| x - x0));
    }
    /// All crack events so far, in the order they formed.
    fn cracks(&self) -> &[CrackEvent];
    /// Bonds/links for visualisation (default: none).
    fn links(&self, out: &mut Vec<Link>) {
        out.clear();
    }
    /// Energy account.
    fn energies(&self) -> Energies;
    /// Interaction statistics.
    fn stats(&self) -> SolverStats;
    /// Per-stage timers.
    fn timers(&self) -> &StageTimers;
    /// The active effects in scene order, each with where it runs in the step.
    fn active_effects(&self) -> Vec<crate::ActiveEffect>;
    /// The method's resolved settings that a scene may leave to a default or to `Auto`
    /// (name, value with how it was chosen), for `saxum info`; none by default.
    fn settings(&self) -> Vec<(&'static str, String)> {
        Vec::new()
    }
    /// The complete evolving state (particles, interactions and their histories, neighbour
    /// lists with their reference positions, cracks, clock, damping accounts, cached time
    /// step), serialised: restored into a solver built from the same scene with
    /// [`restore_state`](Self::restore_state), the run continues bit for bit as if never
    /// stopped. What is built from the scene alone (law, effects, criteria) is not included;
    /// timers are not state.
    fn save_state(&self) -> Result<Vec<u8>, String>;
    /// Replaces the evolving state by one from [`save_state`](Self::save_state) of a solver of
    /// the same scene and method. An error (bytes of another method or particle count, or
    /// corrupt) leaves the solver unusable for the run.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String>;
}
