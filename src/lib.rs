//! # Saxum
//!
//! A research framework that simulates how rock specimens crack and localize damage under
//! load, with two particle methods behind one [`saxum_core::Solver`] trait:
//!
//! * bonded-particle DEM ([`dem`], Scholtès–Donzé law as in Yade's JCFpm);
//! * GPD ([`gpd`], an SPH-like continuum with a nonlinear unified strength criterion, damage
//!   and Weibull heterogeneity).
//!
//! This crate is the facade and the command-line driver: it builds a solver from a scene
//! ([`build_solver`]), runs it against the loading crate's controller ([`run::run_scene`]),
//! and writes the run folder (resolved scene, `curve.csv`, `cracks.csv`, `summary.json`,
//! VTU snapshots, figures and report), with checkpoints to resume an interrupted run
//! ([`checkpoint`]).

pub mod calibrate;
pub mod checkpoint;
pub mod cli;
pub mod compare;
pub mod cost;
pub mod effects;
pub mod lock;
pub mod pool;
pub mod results;
pub mod run;
pub mod runner;
pub mod scene;
pub mod specimen_cache;
pub mod sweep;

pub use saxum_analysis as analysis;
pub use saxum_core as core;
pub use saxum_dem as dem;
pub use saxum_gpd as gpd;
pub use saxum_loading as loading;

use saxum_core::scene::{EffectEntry, MethodSpec};
use saxum_core::specimen::Specimen;
use saxum_core::Solver;
use scene::Scene;

/// Builds the solver a scene asks for, on a generated specimen.
pub fn build_solver(scene: &Scene, specimen: &Specimen) -> Result<Box<dyn Solver>, String> {
    let effects: Vec<&dyn saxum_core::EffectParams> =
        scene.effects.iter().map(|e| e.params()).collect();
    scene
        .method
        .build(specimen, scene.material.density, &effects, scene.seed)
}

/// A P-wave-like modulus of the scene's material (Pa), for servo gain bounds.
pub fn modulus_hint(scene: &Scene) -> f64 {
    scene.method.modulus()
}
