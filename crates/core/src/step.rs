//! The order of one time step, owned here for every method (as LAMMPS's `Verlet::run` owns
//! initial_integrate → pre_force → force → post_force → final_integrate); a method supplies
//! the stages ([`Stages`]) and never writes the order itself.
//!
//! One step of `dt` (kick–drift–kick, velocity Verlet):
//! 1. [`Stages::kick_drift`]: half kick `v += F/m·dt/2` (and ω) with last step's forces, the
//!    grip velocities ([`Boundary::impose_grips`]), drift `x += v·dt`;
//! 2. effects at [`Stage::PreForce`];
//! 3. [`Stages::neighbours`]: neighbour-list update (and the method's boundary images);
//! 4. [`Stages::forces`]: the method's own forces, then wall and grip contacts, measured into
//!    the [`Boundary`] ([`Boundary::measure_grips`]);
//! 5. effects at [`Stage::Force`], then at [`Stage::PostForce`] (an effect the method fuses
//!    with its kick runs inside step 6);
//! 6. [`Stages::kick`]: the second half kick with the new forces;
//! 7. [`Stages::advance_clock`]: time and step count;
//! 8. effects at [`Stage::PostStep`], then [`Stages::after_step`] (crack logs).
//!
//! Walls are moved by the driver (`Boundary::advance`) between steps, after the loading
//! controller has set their velocities from the measurements of the previous step.

use crate::effect::Stage;
use crate::Boundary;

/// The stages of a method's step, called in the order of [`step`].
pub trait Stages {
    /// First half kick, grip velocities, drift.
    fn kick_drift(&mut self, dt: f64, boundary: &Boundary);
    /// Runs the effects registered at `stage`.
    fn effects(&mut self, stage: Stage, dt: f64);
    /// Neighbour-list update (rebuilt only when needed) and boundary images.
    fn neighbours(&mut self, boundary: &Boundary);
    /// The method's forces, wall and grip contacts (measured into `boundary`).
    fn forces(&mut self, dt: f64, boundary: &mut Boundary);
    /// Second half kick.
    fn kick(&mut self, dt: f64, boundary: &Boundary);
    /// Advances the simulated time by `dt` and the step count by one.
    fn advance_clock(&mut self, dt: f64);
    /// Work after the step is complete (crack logs).
    fn after_step(&mut self) {}
}

/// One step of `dt` against `boundary`, in the fixed order above.
pub fn step<S: Stages + ?Sized>(s: &mut S, dt: f64, boundary: &mut Boundary) {
    s.kick_drift(dt, boundary);
    s.effects(Stage::PreForce, dt);
    s.neighbours(boundary);
    s.forces(dt, boundary);
    s.effects(Stage::Force, dt);
    s.effects(Stage::PostForce, dt);
    s.kick(dt, boundary);
    s.advance_clock(dt);
    s.effects(Stage::PostStep, dt);
    s.after_step();
}
