//! # saxum-loading
//!
//! The boundary conditions of every test, the same for both particle methods: rigid planar
//! walls (platens) around the specimen, gripped end layers for direct tension, strain-rate
//! control with a smooth ramp from rest, servo control of stress-controlled wall pairs, the
//! stress paths of triaxial and true-triaxial tests, and the measurement of stresses and
//! strains from the walls and grips.
//!
//! The driver calls, once per step:
//! 1. [`Controller::control`] — sets wall and grip velocities from the last measurements;
//! 2. `Boundary::advance(dt)` and `solver.step(dt, &mut boundary)` (the solver writes the wall
//!    forces, stiffnesses and contact counts and the grip forces);
//! 3. [`Controller::measure`] (every output row), then optionally
//!    [`Controller::measure_particles`] to fill the strains of axes that have no walls.
//!
//! ## Conventions
//! * Everything the controller reports is **rock mechanics**: stresses compression positive
//!   (Pa), strains **shortening positive**. Index 1 is the σ1 (loading) axis.
//! * Axes: σ1 is the loading axis. For Uniaxial, Triaxial, DirectTension and Brazilian tests
//!   σ2 and σ3 are the two other coordinate axes in increasing index order; for TrueTriaxial
//!   `axis2` is given and σ3 is the remaining axis; Hydrostatic and Free use (y, x, z) (y is
//!   the project's default axial direction). The row records them in `axes`.
//! * Strain of an axis with two walls: ε = (L0 − L)/L0, L the current distance between the
//!   specimen faces — the wall separation plus the two walls' contact penetrations
//!   (`Wall::penetration`, set by solvers whose wall contact is a numerical spring: DEM) — and
//!   L0 the initial one (the specimen's bounding box extent, where the walls start). Without
//!   the penetration term, a bonded DEM sample 12 particles tall reads a platen strain 19%
//!   larger than its interior strain (measured: 1.51e-3 vs 1.22e-3 at the same load), all of
//!   it the overlap of the sphere–wall springs. Direct tension:
//!   ε1 = −(d_high − d_low)/L_g from the grip displacements along the axis, with the gauge
//!   length L_g = L0 − 2·grip (the free, ungripped length; the grips are rigid). Axes without
//!   walls report NaN from [`Controller::measure`]; [`Controller::measure_particles`] fills them
//!   with the homogeneous strain fitted to the particle displacements.
//! * Stress of an axis with walls: σ_k = (mean compressive normal load of its two walls) / A_k,
//!   A_k = the product of the current wall separations of the two other axes; an axis without
//!   walls contributes its **initial bounding-box extent** (uniaxial, Brazilian, direct
//!   tension use the initial lateral extents). Axes without walls or grips are free surfaces
//!   and report σ = 0. Direct tension: σ1 = (F_high − F_low)·e_axis / (2·A0) from the grip
//!   forces, so **tension is negative in the curve row** (`sig[0] < 0`, `eps[0] < 0`).
//! * [`Controller::axial`] returns the axial stress and strain **in the sense of the test**:
//!   `(σ1, ε1)` for compression tests and `(−σ1, −ε1)` (tensile stress and extension,
//!   positive) for direct tension, so the driver's peak and post-peak logic needs no special
//!   case. [`Controller::loading_sense`] gives the sign (+1 compression, −1 tension).
//! * Brazilian: σ1 in the row is the mean platen pressure P/(D·t) (general rule, initial
//!   extents); the indirect tensile stress at the disc centre, 2P/(π·D·t), is
//!   [`Controller::splitting_tensile_stress`].
//! * Rates: `Rate::Velocity(v)` moves each platen (grip) at `v`; `Rate::StrainRate(r)` moves
//!   each at `v = r·L0/2` (engineering rate on the initial length L0, or the gauge length for
//!   grips). The rate ramps from rest as v(t) = v·(1 − cos(π·τ))/2, τ = (t − t_start)/ramp_time
//!   clipped to [0, 1] (velocity and acceleration continuous, zero acceleration at both ends);
//!   `ramp_time = 0` starts at full rate. t_start is the start of axial loading.
//! * Phases: [`Controller::phase`] is 0 during consolidation and the σ2 raise (and always for
//!   Hydrostatic and Free tests), 1 during axial loading (from the start for Uniaxial,
//!   DirectTension and Brazilian).
//!
//! ## Servo law
//! A stress-controlled pair with target σ* measures ΔF = (σ − σ*)·A (N; positive: too much
//! compression). Moving each wall of the pair inward by δ raises the load on each wall by at
//! most k·δ, where k is the wall's contact stiffness (the instantaneous response: the particles
//! have not moved yet; any later relaxation of the specimen only lowers it). The deadbeat step
//! is therefore δ = −ΔF/k, and the servo commands a fraction α = `servo.gain` ∈ (0, 1] of it per
//! step: **v_in = −α·ΔF/(k·dt)**, so the error contracts by the factor (1 − α·k_true/k) ∈ [0, 1)
//! each step. k = max(k_wall, k_hint) with k_wall the mean measured `wall.stiffness` of the
//! pair and k_hint = 2·M·A/L (M = `modulus_hint`, L the current wall separation: both walls move
//! δ, the specimen shortens by 2δ), which bounds the speed before any contact exists and when
//! few contacts are measured. The speed is then clipped to `servo.max_velocity` if given. Both
//! walls of a pair move symmetrically (low wall +v_in along the axis, high wall −v_in).
//! A stage is complete when every servo axis is within `servo.tolerance` (relative) of its
//! target for `servo.settle_steps` consecutive control steps.
//!
//! **Target ramp** (`servo.ramp_time` = T > 0): in each stress-path stage the servo aims at
//! σ*(t) = σ0 + (σ* − σ0)·(1 − cos(π·τ))/2, τ = (t − t_stage)/T clipped, σ0 the stress of the
//! axis when the stage began (the profile of the axial rate ramp); the stage still completes
//! only at the final targets. The deadbeat step above assumes a quasi-static response, but in
//! a dynamic specimen only the first particle layer answers within a step: a step target
//! from rest commands wall speeds of order α·σ*·L/(2·M·dt) (tens of m/s for 20 MPa on a
//! 0.1 m rock cube), whose impact stress ρ·c·v exceeds the rock's strength. Measured (GPD
//! slab, σ2 = σ3 = 20 MPa): 4,149 particles cracked in the first 12 steps of consolidation
//! with T = 0, none with T = 0.5 ms (about ten P-wave transits of the specimen).
//!
//! Stress paths: Triaxial — stage 0 hydrostatic consolidation, all six walls servo to the
//! confining stress; stage 1 axial walls at the (ramped) rate, lateral servos hold σ3.
//! TrueTriaxial — hydrostatic to σ3; then σ2 raised by its servo to its target with the σ1
//! walls following to σ2 as well (Mogi's path, keeps σ1 ≥ σ2 ≥ σ3) while σ3 is held; then axial
//! loading with σ2 and σ3 servo-controlled independently.
//!
//! ## How a solver must treat walls and grips
//! * At the start of a step clear the measurements ([`Boundary::clear_measurements`]) and
//!   accumulate them over the step's contacts only. Skip walls with `active == false`.
//! * A `Low` wall closes the face at low coordinate: the particles lie at `x[axis] > pos`, the
//!   wall pushes them towards +axis; a `High` wall pushes towards −axis.
//!   [`Wall::overlap`] (`r − sign·(x[axis] − pos)`, > 0 in contact) is the overlap of a sphere;
//!   GPD may use a penalty distance from its kernel support instead, with the same signs.
//! * Contacts are compression only: the normal force on the particle is f_n·`wall.normal()`
//!   with f_n = k_n·overlap ≥ 0 (never pulling). The particle receives +f, **`wall.force`
//!   accumulates the reaction −f** (force by the particles on the wall), so
//!   [`Wall::normal_load`] = `−sign·force[axis]` is positive when the specimen presses on the wall.
//! * `wall.stiffness` accumulates the tangent normal stiffness k_n (N/m) of each contact,
//!   `wall.contacts` counts them. The servo's stability bound relies on this sum: report the
//!   stiffness that relates a wall displacement to the change of the contact force.
//! * Friction (`wall.friction` = μ > 0): tangential force on the particle opposing the slip
//!   velocity relative to the wall (walls move only along their axis, so the wall's tangential
//!   velocity is zero), |f_t| ≤ μ·f_n; its reaction also goes into `wall.force`.
//! * Walls are moved by the driver (`Boundary::advance`), never by the solver; `wall.vel` is
//!   available for relative velocities.
//! * Grips: every particle with the grip's flag bit takes the grip's velocity `grip.vel` (all
//!   three components) in the drift; `grip.force` is the sum of the forces on its members
//!   from the non-member particles (bonds, pairs, contacts), computed before the prescribed
//!   velocity overrides them. For a pull apart the high grip's force along the axis is then
//!   negative (the specimen holds it back).
//!
//! ## Modules
//! * `program` — the kind of test, its stages, the control mode of each axis, the ramp;
//! * `construct` — [`Controller::new`] and [`LoadingError`]: walls, grips, validation;
//! * `controller` — the [`Controller`] state and the per-step [`Controller::control`];
//! * `servo` — the servo speed, ramped targets and settle test of the stress-controlled pairs;
//! * `measure` — stresses, strains, areas and curve rows from the walls, grips and particles;
//! * [`mock`] — an elastic box that stands in for a solver in the tests.
//!
//! [`Boundary::clear_measurements`]: saxum_core::Boundary::clear_measurements
//! [`Wall::overlap`]: saxum_core::Wall::overlap
//! [`Wall::normal_load`]: saxum_core::Wall::normal_load

mod construct;
mod controller;
mod measure;
pub mod mock;
mod program;
mod servo;

pub use construct::LoadingError;
pub use controller::Controller;
pub use program::{ramp_factor, Stage};

#[cfg(test)]
mod tests;
