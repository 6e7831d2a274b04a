//! The scene types of this build: the core's [`saxum_core::scene::Scene`] with the method
//! enum ([`Method`], one line per method crate) and the effect enum
//! ([`crate::effects::EffectConfig`], one line per effect).

pub use crate::effects::EffectConfig;
pub use saxum_core::scene::*;
use std::path::Path;

saxum_core::method_registry! {
    /// The particle method of a scene and its parameters.
    pub enum Method {
        /// Bonded-particle DEM (Scholtès–Donzé / Yade JCFpm law).
        Dem(saxum_dem::DemConfig),
        /// General Particle Dynamics (SPH solid with unified strength criterion and damage).
        Gpd(saxum_gpd::GpdConfig),
    }
}

/// A complete scene of this build.
pub type Scene = saxum_core::scene::Scene<Method, EffectConfig>;
/// A scene with the file it came from.
pub type LoadedScene = saxum_core::scene::LoadedScene<Method, EffectConfig>;

/// Makes `s` write only what a run's results are read from (`curve.csv`, the summary and
/// the analysis): no VTU snapshots, strain snapshots or figures. For runs whose folder is a
/// by-product (calibration evaluations, the pilot of `saxum info --pilot`).
pub fn results_only(s: &mut Scene) {
    s.output.snapshot_every = None;
    s.output.strain_every = None;
    s.output.plots = false;
}

/// Reads, parses and validates a scene file.
pub fn load(path: &Path) -> Result<LoadedScene, SceneError> {
    saxum_core::scene::load(path)
}

/// Reads a scene file, applies `--set path=value` overrides, parses and validates it.
pub fn load_with(path: &Path, sets: &[String]) -> Result<LoadedScene, SceneError> {
    saxum_core::scene::load_with(path, sets)
}

/// As [`load_with`], on scene text given for the file `path` (not read; it names the scene in
/// errors, and relative paths in the scene resolve against its folder).
pub fn load_text_with(
    text: String,
    path: &Path,
    sets: &[String],
) -> Result<LoadedScene, SceneError> {
    saxum_core::scene::load_text_with(text, path, sets)
}

/// Parses and validates scene text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
    saxum_core::scene::parse(text, file)
}

impl Method {
    /// The DEM parameters, if this is a DEM scene.
    pub fn dem(&self) -> Option<&saxum_dem::DemConfig> {
        match self {
            Method::Dem(c) => Some(c),
            _ => None,
        }
    }
    /// The GPD parameters, if this is a GPD scene.
    pub fn gpd(&self) -> Option<&saxum_gpd::GpdConfig> {
        match self {
            Method::Gpd(c) => Some(c),
            _ => None,
        }
    }
}
