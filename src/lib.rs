//! # Saxum
//!
//! A research framework that simulates how rock specimens crack and localize damage under
//! load, with two particle methods behind one [`Solver`](saxum_core::Solver) trait:
//!
//! * bonded-particle DEM ([`dem`], Scholtès–Donzé law as in Yade's JCFpm);
//! * GPD ([`gpd`], an SPH-like continuum with a nonlinear unified strength criterion, damage
//!   and Weibull heterogeneity).
//!
//! This crate is the facade and the command-line driver: it builds a solver from a scene
//! ([`build_solver`]), runs it against the loading crate's controller ([`run::run_scene`]),
//! and writes the run folder (resolved scene, `curve.csv`, `cracks.csv`, `summary.json`,
//! VTU snapshots, figures and report).

pub mod run;

pub use saxum_analysis as analysis;
pub use saxum_core as core;
pub use saxum_dem as dem;
pub use saxum_gpd as gpd;
pub use saxum_loading as loading;

use saxum_core::scene::{MethodConfig, Scene};
use saxum_core::specimen::Specimen;
use saxum_core::Solver;

/// Builds the solver a scene asks for, on a generated specimen.
pub fn build_solver(scene: &Scene, specimen: &Specimen) -> Result<Box<dyn Solver>, String> {
    let rho = scene.material.density;
    match &scene.method {
        MethodConfig::Dem(c) => {
            saxum_dem::DemSolver::new(specimen, rho, c, &scene.effects, scene.seed)
                .map(|s| Box::new(s) as Box<dyn Solver>)
                .map_err(|e| format!("dem setup: {e}"))
        }
        MethodConfig::Gpd(c) => {
            saxum_gpd::GpdSolver::new(specimen, rho, c, &scene.effects, scene.seed)
                .map(|s| Box::new(s) as Box<dyn Solver>)
                .map_err(|e| format!("gpd setup: {e}"))
        }
    }
}

/// A P-wave-like modulus of the scene's material (Pa), for servo gain bounds.
pub fn modulus_hint(scene: &Scene) -> f64 {
    match &scene.method {
        MethodConfig::Dem(c) => c.young,
        MethodConfig::Gpd(c) => {
            let k = c.young / (3.0 * (1.0 - 2.0 * c.poisson));
            let g = c.young / (2.0 * (1.0 + c.poisson));
            k + 4.0 * g / 3.0
        }
    }
}
