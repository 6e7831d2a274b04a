//! # saxum-core
//!
//! Shared foundation of Saxum, used by both particle methods:
//!
//! * [`particles`] — the particle set in flat arrays (structure of arrays), spatially sorted in
//!   Morton order, with a map back to the original particle ids;
//! * [`neighbor`] — a cell grid with a Verlet skin for repeated pair detection, and
//!   [`kdtree`] (kiddo) for one-off radius and nearest queries;
//! * [`integrate`] — explicit kick–drift–kick (leapfrog / velocity-Verlet) time integration of
//!   translation and rotation, and critical time-step estimates;
//! * [`solver`] — the [`solver::Solver`] trait that every particle method implements;
//! * [`effect`] — effect composition: stages, stage masks and the state each effect needs;
//! * [`boundary`] — rigid planar walls and gripped particle groups that the loading crate drives
//!   and each solver contacts in its own way;
//! * [`crack`] — the crack-event record shared by both methods;
//! * [`specimen`] — packings, lattices and `x y z r` import;
//! * [`scene`] — the RON scene-file types and their validation with file:line:field errors;
//! * [`stress`] — sign conventions and principal stresses;
//! * [`strength`] — rock strength criteria as pure formulas (Mohr–Coulomb, linear and
//!   nonlinear unified), shared by the continuum method and the criterion fits;
//! * [`timers`] — per-stage wall-clock timers reported at the end of a run;
//! * [`record`] — `curve.csv` rows and the crack log;
//! * [`energy`] — the work of the walls and grips for the energy balance;
//! * [`guard`] — run-time checks of the state (non-finite values, runaway energy, particles
//!   far out of the specimen);
//! * [`io`] — atomic file output (temp file + rename);
//! * [`simd`] — the run-time choice of the SIMD instruction set of the hot loops.
//!
//! ## Units and sign convention
//! SI units throughout (m, kg, s, N, Pa, J). **Internally stress is tension positive**
//! (continuum-mechanics convention, σ = −pI + S). Every user-facing output converts to the
//! rock-mechanics convention, **compression positive**, σ1 ≥ σ2 ≥ σ3, with
//! [`stress::to_rock`].

pub mod boundary;
pub mod checkpoint;
pub mod crack;
pub mod effect;
pub mod effects;
pub mod energy;
pub mod guard;
pub mod integrate;
pub mod io;
pub mod kdtree;
pub mod neighbor;
pub mod particles;
pub mod record;
pub mod rng;
pub mod scene;
pub mod simd;
pub mod solver;
pub mod specimen;
pub mod step;
pub mod strength;
pub mod stress;
pub mod timers;

/// 3-vector of f64 (position, velocity, force, ...), SI units.
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3×3 matrix of f64 (stress, strain, velocity gradient), SI units.
pub type Mat3 = nalgebra::Matrix3<f64>;

pub use boundary::{Boundary, Grip, Side, Wall};
pub use crack::{CrackEvent, CrackMode};
pub use effect::{
    ActiveEffect, BodyState, Effect, EffectKind, EffectParams, EffectSet, Needs, Placement, Stage,
    StageMask,
};
pub use particles::ParticleSet;
pub use solver::{Energies, Solver, SolverStats};
pub use timers::StageTimers;
