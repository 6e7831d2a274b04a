//! # saxum-analysis
//!
//! Post-processing of Saxum runs, for rock-mechanics users who look at results in ParaView and
//! in plots. All user-facing quantities follow REFERENCE §0: SI units, **compression positive**
//! stresses, **shortening positive** strains, σ1 ≥ σ2 ≥ σ3.
//!
//! * [`curve`] — stress–strain analysis: E, ν, peak, residual, σci, σcd, the stages 0–1–2–3–4
//!   of seed 001 Fig. 5 and the crack counts and shares per stage and mode;
//! * [`strain`] — per-particle displacement gradient by weighted least squares, small strain,
//!   volumetric and deviatoric invariants, incremental fields between two frames;
//! * [`localization`] — concentration index of a scalar field, localization onset, band plane
//!   fits (total least squares), number of bands and a failure-mode classifier;
//! * [`vtu`] — VTK XML UnstructuredGrid / PVD writer (ASCII or inline base64) and a reader;
//! * [`plot`] — PNG and SVG figures (plotters, embedded DejaVu Sans font);
//! * [`fit`] — least-squares fits of the strength criteria (nonlinear and linear unified,
//!   Hoek–Brown, Mohr–Coulomb) to true-triaxial failure data (`saxum fit`);
//! * [`report`](mod@report) — `saxum report RUNDIR`: reads a run folder, writes `figures/`, `report.md`
//!   and `analysis.json`.

pub mod curve;
pub mod fit;
pub mod localization;
pub mod plot;
pub mod report;
pub mod strain;
pub mod vtu;

pub use curve::{analyze_curve, CurveAnalysis, CurveOptions};
pub use localization::{BandAnalysis, BandOptions, FailureMode};

pub use report::{report, report_with, ReportOptions, ReportSummary};
pub use strain::{StrainField, StrainOptions};
pub use vtu::{BondFrame, Encoding, ParticleFrame, SnapshotWriter};

use std::path::PathBuf;

/// Errors of the analysis crate.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be parsed.
    #[error("{path}: {msg}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// The curve has no usable loading part (no rows with phase == 1, or no stress).
    #[error("curve analysis: {0}")]
    Curve(String),
    /// A figure could not be drawn.
    #[error("plot {path}: {msg}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
}

impl AnalysisError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AnalysisError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn parse(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        AnalysisError::Parse {
            path: path.into(),
            msg: msg.into(),
        }
    }
}
