//! Errors raised while building a [`DemSolver`](crate::DemSolver). Each message names the
//! offending parameter, effect or particle so a scene author can fix it directly.

use thiserror::Error;

/// Setup errors of the bonded DEM.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DemError {
    /// The specimen holds no sphere.
    #[error("the specimen is empty: the bonded DEM needs at least one sphere")]
    EmptySpecimen,
    /// `centers` and `radii` differ in length.
    #[error("specimen has {centers} centres but {radii} radii")]
    LengthMismatch {
        /// Number of centres.
        centers: usize,
        /// Number of radii.
        radii: usize,
    },
    /// A radius is not a finite positive number.
    #[error("sphere {id} has radius {radius}: radii must be finite and > 0")]
    BadRadius {
        /// Original id of the sphere.
        id: usize,
        /// The radius.
        radius: f64,
    },
    /// A centre is not finite.
    #[error("sphere {id} has a non-finite centre")]
    BadCenter {
        /// Original id of the sphere.
        id: usize,
    },
    /// The density is not a finite positive number.
    #[error("density must be a finite number > 0 (kg/m³), got {0}")]
    BadDensity(f64),
    /// A `DemConfig` value failed validation.
    #[error("DEM parameter `{field}`: {message}")]
    Config {
        /// Field path (`dem.young`, ...).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The scene lists an effect this method does not implement.
    #[error("effect {0} does not apply to the dem method")]
    UnsupportedEffect(&'static str),
    /// The same effect is listed twice.
    #[error("effect {0} is listed twice")]
    DuplicateEffect(&'static str),
    /// The target coordination cannot be reached within the largest allowed interaction range.
    #[error(
        "target coordination N = {target} cannot be reached: γ_int = {gamma_max} gives only \
         N = {reached}"
    )]
    CoordinationUnreachable {
        /// Requested mean coordination.
        target: f64,
        /// Coordination at the largest range searched.
        reached: f64,
        /// The largest range searched.
        gamma_max: f64,
    },
}
