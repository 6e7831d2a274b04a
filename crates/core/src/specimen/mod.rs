//! Specimen generation (placeholder until the generator lands).
#![allow(missing_docs)]
use serde::{Deserialize, Serialize};
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SpecimenConfig {
    Packing {
        shape: Shape,
        count: usize,
        radius_ratio: f64,
    },
    Lattice {
        shape: Shape,
        kind: LatticeKind,
        spacing: f64,
    },
    Import {
        path: String,
    },
}
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    Box {
        size: [f64; 3],
    },
    Cylinder {
        radius: f64,
        height: f64,
        axis: usize,
    },
}
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LatticeKind {
    SimpleCubic,
    Hcp,
}
pub struct Specimen {
    pub centers: Vec<crate::Vec3>,
    pub radii: Vec<f64>,
    pub shape: Option<Shape>,
    pub bbox_min: crate::Vec3,
    pub bbox_max: crate::Vec3,
    pub lattice_spacing: Option<f64>,
}
#[derive(Debug)]
pub struct SpecimenError(pub String);
impl std::fmt::Display for SpecimenError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SpecimenError {}
pub fn generate(
    _cfg: &SpecimenConfig,
    _seed: u64,
    _base: &std::path::Path,
) -> Result<Specimen, SpecimenError> {
    Err(SpecimenError("specimen generator not built yet".into()))
}
impl Specimen {
    pub fn len(&self) -> usize {
        self.radii.len()
    }
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }
    pub fn porosity(&self) -> f64 {
        0.0
    }
    pub fn rmin(&self) -> f64 {
        self.radii.iter().cloned().fold(f64::INFINITY, f64::min)
    }
    pub fn rmax(&self) -> f64 {
        self.radii.iter().cloned().fold(0.0, f64::max)
    }
    pub fn max_overlap(&self) -> f64 {
        0.0
    }
    pub fn mean_coordination(&self, _g: f64) -> f64 {
        0.0
    }
}
