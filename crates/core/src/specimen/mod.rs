//! Specimen generation: the initial particle assembly of a rock sample.
//!
//! Three sources, selected by [`SpecimenConfig`] in the scene file (RON):
//! * [`SpecimenConfig::Packing`]: a dense random polydisperse sphere packing
//!   compacted against the flat (and, for cylinders, curved) boundaries of the
//!   shape by radius growth with soft-sphere energy minimisation (FIRE), the
//!   analogue of Yade's radius-growth compaction between frictionless walls;
//!   see `packing.rs`.
//! * [`SpecimenConfig::Lattice`]: simple-cubic or hexagonal-close-packed
//!   lattices for continuum particle methods (`lattice.rs`).
//! * [`SpecimenConfig::Import`]: `x y z r` text files as exported by Yade or
//!   LAMMPS users (`xyzr.rs`).
//!
//! All lengths are in metres. Everything is deterministic for a given seed.

// `!(x >= lo)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod grid;
mod lattice;
mod packing;
mod xyzr;

#[cfg(test)]
mod tests;

use std::path::Path;

pub use xyzr::{parse_xyzr, read_xyzr, write_xyzr};

type Vec3 = nalgebra::Vector3<f64>;

/// Largest particle count a specimen may have (guards against configs that
/// would exhaust memory).
pub const MAX_PARTICLES: usize = 50_000_000;

/// Largest accepted `radius_ratio` of a packing.
pub const MAX_RADIUS_RATIO: f64 = 20.0;

/// Scene-file config (RON via serde). Lengths in metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SpecimenConfig {
    /// Dense random polydisperse packing compacted against its own boundaries.
    Packing {
        /// Region filled by the packing.
        shape: Shape,
        /// Number of spheres (>= 2).
        count: usize,
        /// Rmax/Rmin; radii are uniform in [Rmin, Rmax] (>= 1).
        radius_ratio: f64,
        /// Compaction protocol ([`Compaction`]; `Auto` when absent).
        #[serde(default)]
        compaction: Compaction,
    },
    /// Regular lattice: particle radius = spacing/2.
    Lattice {
        /// Region filled by the lattice.
        shape: Shape,
        /// Lattice type.
        kind: LatticeKind,
        /// Nearest-neighbour distance (m).
        spacing: f64,
    },
    /// `x y z r` text file as exported by Yade or LAMMPS users; path relative
    /// to the scene file's folder.
    Import {
        /// File path, relative to the scene file's folder (or absolute).
        path: String,
    },
}

/// Compaction protocol of a `Packing` (`packing` module docs). Both compact radius growth
/// against the specimen's frictionless walls and end with the same overlap limit; they place
/// different spheres for the same seed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Compaction {
    /// `Growth` below [`PRESSURE_FROM`] spheres, `Pressure` from there on.
    #[default]
    Auto,
    /// Radius growth in steps, each relaxed to the overlap tolerance, the step halved after a
    /// jammed relaxation, then over-compression cycles (porosity 0.376 for 10,000 spheres of
    /// radius ratio 2 in a box). The iteration count grows quickly with the sphere count.
    Growth,
    /// Continuous radius growth steered to a target overlap, then over-compression and
    /// decompression cycles through decreasing targets (porosity 0.374 for 10,000 and 0.360
    /// for 100,000 spheres of radius ratio 2 in a box), in about a third of the iterations.
    Pressure,
}

/// `Compaction::Auto` uses `Pressure` from this many spheres.
pub const PRESSURE_FROM: usize = 20_000;

impl Compaction {
    /// The protocol used for `count` spheres (`Auto` resolved).
    pub fn resolve(self, count: usize) -> Compaction {
        match self {
            Compaction::Auto if count >= PRESSURE_FROM => Compaction::Pressure,
            Compaction::Auto => Compaction::Growth,
            c => c,
        }
    }
}

/// Geometric region of a specimen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// Axis-aligned box from the origin to `size`.
    Box {
        /// Edge lengths along x, y, z (m).
        size: [f64; 3],
    },
    /// Cylinder of `radius` and `height` along `axis` (0=x,1=y,2=z); its
    /// bounding box starts at the origin.
    Cylinder {
        /// Cylinder radius (m).
        radius: f64,
        /// Cylinder length along `axis` (m).
        height: f64,
        /// Axis index: 0 = x, 1 = y, 2 = z.
        axis: usize,
    },
}

impl Shape {
    /// Volume of the shape (m³).
    pub fn volume(&self) -> f64 {
        match *self {
            Shape::Box { size } => size[0] * size[1] * size[2],
            Shape::Cylinder { radius, height, .. } => {
                std::f64::consts::PI * radius * radius * height
            }
        }
    }

    /// Upper corner of the bounding box (the lower corner is the origin).
    pub fn extent(&self) -> Vec3 {
        match *self {
            Shape::Box { size } => Vec3::new(size[0], size[1], size[2]),
            Shape::Cylinder {
                radius,
                height,
                axis,
            } => {
                let mut e = Vec3::repeat(2.0 * radius);
                e[axis.min(2)] = height;
                e
            }
        }
    }

    /// How far a sphere of radius `r` at `c` sticks out of the shape (m);
    /// <= 0 when it is fully inside.
    pub fn protrusion(&self, c: &Vec3, r: f64) -> f64 {
        match *self {
            Shape::Box { size } => {
                let mut p = f64::NEG_INFINITY;
                for k in 0..3 {
                    p = p.max(r - c[k]).max(c[k] + r - size[k]);
                }
                p
            }
            Shape::Cylinder {
                radius,
                height,
                axis,
            } => {
                let a = axis.min(2);
                let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                let rho = (c[u] - radius).hypot(c[v] - radius);
                (rho + r - radius).max(r - c[a]).max(c[a] + r - height)
            }
        }
    }

    /// Smallest dimension of the shape (box edge, cylinder diameter or height).
    pub fn min_dimension(&self) -> f64 {
        match *self {
            Shape::Box { size } => size[0].min(size[1]).min(size[2]),
            Shape::Cylinder { radius, height, .. } => (2.0 * radius).min(height),
        }
    }
}

/// Lattice type of [`SpecimenConfig::Lattice`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LatticeKind {
    /// Simple cubic: centres at `(i + 0.5) dx`, 6 neighbours.
    SimpleCubic,
    /// Hexagonal close packed (ABAB stacking along z for boxes and along the
    /// axis for cylinders), nearest-neighbour distance `dx`, 12 neighbours.
    Hcp,
}

/// A generated or imported particle assembly.
#[derive(Debug, Clone, PartialEq)]
pub struct Specimen {
    /// Sphere centres (m).
    pub centers: Vec<Vec3>,
    /// Sphere radii (m).
    pub radii: Vec<f64>,
    /// Generating shape; `None` for imports.
    pub shape: Option<Shape>,
    /// Lower corner of the bounding box of the particle surfaces (min of c - r).
    pub bbox_min: Vec3,
    /// Upper corner of the bounding box of the particle surfaces (max of c + r).
    pub bbox_max: Vec3,
    /// `Some(dx)` for lattices.
    pub lattice_spacing: Option<f64>,
}

impl Specimen {
    /// Builds a specimen and computes its bounding box.
    pub fn new(
        centers: Vec<Vec3>,
        radii: Vec<f64>,
        shape: Option<Shape>,
        lattice_spacing: Option<f64>,
    ) -> Specimen {
        let (bbox_min, bbox_max) = surface_bbox(&centers, &radii);
        Specimen {
            centers,
            radii,
            shape,
            bbox_min,
            bbox_max,
            lattice_spacing,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.centers.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.centers.is_empty()
    }

    /// Volume the porosity refers to: the shape's, or the bounding box's for
    /// imports.
    pub fn reference_volume(&self) -> f64 {
        match &self.shape {
            Some(s) => s.volume(),
            None => {
                let e = self.bbox_max - self.bbox_min;
                e[0] * e[1] * e[2]
            }
        }
    }

    /// `1 - sum(4/3 pi r^3) / V` with V the shape volume (bounding-box volume
    /// when `shape` is `None`).
    pub fn porosity(&self) -> f64 {
        let solid: f64 = self
            .radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum();
        let v = self.reference_volume();
        if v > 0.0 {
            1.0 - solid / v
        } else {
            0.0
        }
    }

    /// Largest `ri + rj - dij` over touching pairs (m); 0 if none.
    pub fn max_overlap(&self) -> f64 {
        let r = &self.radii;
        let mut m = 0.0f64;
        grid::for_each_pair_within(
            &self.centers,
            2.0 * self.rmax(),
            |i, j| r[i] + r[j],
            |i, j, d| m = m.max(r[i] + r[j] - d),
        );
        m
    }

    /// Smallest radius (m); 0 when empty.
    pub fn rmin(&self) -> f64 {
        if self.radii.is_empty() {
            return 0.0;
        }
        self.radii.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Largest radius (m); 0 when empty.
    pub fn rmax(&self) -> f64 {
        self.radii.iter().copied().fold(0.0, f64::max)
    }

    /// Mean number of neighbours j with `dij <= gamma (ri + rj)` per particle
    /// (`2 * pairs / N`).
    pub fn mean_coordination(&self, gamma: f64) -> f64 {
        if self.is_empty() || !(gamma > 0.0) || !gamma.is_finite() {
            return 0.0;
        }
        let r = &self.radii;
        let mut pairs = 0usize;
        grid::for_each_pair_within(
            &self.centers,
            2.0 * gamma * self.rmax(),
            |i, j| gamma * (r[i] + r[j]),
            |_, _, _| pairs += 1,
        );
        2.0 * pairs as f64 / self.len() as f64
    }

    /// Largest protrusion of a sphere out of the generating shape (m); <= 0
    /// when all are inside; 0 for imports.
    pub fn max_protrusion(&self) -> f64 {
        match &self.shape {
            Some(s) => self
                .centers
                .iter()
                .zip(&self.radii)
                .map(|(c, &r)| s.protrusion(c, r))
                .fold(f64::NEG_INFINITY, f64::max),
            None => 0.0,
        }
    }
}

fn surface_bbox(centers: &[Vec3], radii: &[f64]) -> (Vec3, Vec3) {
    if centers.is_empty() {
        return (Vec3::zeros(), Vec3::zeros());
    }
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for (c, &r) in centers.iter().zip(radii) {
        for k in 0..3 {
            lo[k] = lo[k].min(c[k] - r);
            hi[k] = hi[k].max(c[k] + r);
        }
    }
    (lo, hi)
}

/// Errors of specimen generation and import.
#[derive(Debug, thiserror::Error)]
pub enum SpecimenError {
    /// A config field has a bad value.
    #[error("specimen.{field} {reason}")]
    InvalidConfig {
        /// Dotted field name below `specimen`, e.g. `radius_ratio`.
        field: String,
        /// What is wrong, including the bad value.
        reason: String,
    },
    /// The file could not be read.
    #[error("cannot read specimen file {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A data row does not hold exactly four numbers.
    #[error("{path}:{line}: expected 4 numbers `x y z r`, found `{found}`")]
    Parse {
        /// File path.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The offending line (trimmed).
        found: String,
    },
    /// A row holds NaN or an infinity.
    #[error("{path}:{line}: non-finite value in `{found}` (every value must be a finite number)")]
    NonFinite {
        /// File path.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The offending line (trimmed).
        found: String,
    },
    /// A row has a radius <= 0.
    #[error("{path}:{line}: radius must be > 0, got {radius}")]
    NonPositiveRadius {
        /// File path.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The bad radius.
        radius: f64,
    },
    /// The file holds no particle rows.
    #[error("{path}: no particles (file is empty or holds only comments)")]
    EmptyFile {
        /// File path.
        path: String,
    },
    /// The file holds a single sphere.
    #[error("{path}:{line}: the file holds one sphere; a specimen needs at least 2")]
    TooFew {
        /// File path.
        path: String,
        /// Line of the sphere.
        line: usize,
    },
    /// A sphere lies far from the others (see [`xyzr`](self::read_xyzr) for the rule).
    #[error(
        "{path}:{line}: the sphere at ({x}, {y}, {z}) lies {dist:.4e} m from the median \
         centre ({mx:.4e}, {my:.4e}, {mz:.4e}) of the packing, more than {factor} × its \
         robust size {size:.4e} m: a stray sphere (a unit or column error?)"
    )]
    FarAway {
        /// File path.
        path: String,
        /// Line of the sphere.
        line: usize,
        /// Its centre.
        x: f64,
        /// Its centre.
        y: f64,
        /// Its centre.
        z: f64,
        /// Distance from the median centre (m).
        dist: f64,
        /// Median centre.
        mx: f64,
        /// Median centre.
        my: f64,
        /// Median centre.
        mz: f64,
        /// The robust size (m).
        size: f64,
        /// The allowed multiple of the robust size.
        factor: f64,
    },
    /// Two spheres share their centre.
    #[error(
        "{path}:{line_a} and line {line_b}: the spheres have the same centre ({x}, {y}, {z}) \
         (distance {dist:e} m, radii {ra} and {rb} m): a repeated or concentric sphere has no \
         contact normal"
    )]
    Coincident {
        /// File path.
        path: String,
        /// Line of the first sphere.
        line_a: usize,
        /// Line of the second sphere.
        line_b: usize,
        /// The first sphere's centre.
        x: f64,
        /// The first sphere's centre.
        y: f64,
        /// The first sphere's centre.
        z: f64,
        /// Centre distance (m).
        dist: f64,
        /// First radius (m).
        ra: f64,
        /// Second radius (m).
        rb: f64,
    },
    /// Two spheres overlap by more than the accepted fraction of the smaller radius.
    #[error(
        "{path}:{line_a} and line {line_b}: the spheres overlap by {overlap:.4e} m, more than \
         {fraction} of the smaller radius {rmin:e} m (centre distance {dist:.4e} m, radii {ra} \
         and {rb} m): a packing overlaps by a small fraction of a radius"
    )]
    HeavyOverlap {
        /// File path.
        path: String,
        /// Line of the first sphere.
        line_a: usize,
        /// Line of the second sphere.
        line_b: usize,
        /// Overlap ri + rj − d (m).
        overlap: f64,
        /// The accepted fraction.
        fraction: f64,
        /// The smaller radius (m).
        rmin: f64,
        /// Centre distance (m).
        dist: f64,
        /// First radius (m).
        ra: f64,
        /// Second radius (m).
        rb: f64,
    },
    /// Generation produced an unusable specimen (e.g. an empty lattice).
    #[error("specimen generation failed: {0}")]
    Generation(String),
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> SpecimenError {
    SpecimenError::InvalidConfig {
        field: field.into(),
        reason: reason.into(),
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), SpecimenError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and > 0, got {v}")))
    }
}

fn validate_shape(shape: &Shape) -> Result<(), SpecimenError> {
    match *shape {
        Shape::Box { size } => {
            for (k, &v) in size.iter().enumerate() {
                check_positive(&format!("shape.size[{k}]"), v)?;
            }
        }
        Shape::Cylinder {
            radius,
            height,
            axis,
        } => {
            check_positive("shape.radius", radius)?;
            check_positive("shape.height", height)?;
            if axis > 2 {
                return Err(invalid(
                    "shape.axis",
                    format!("must be 0 (x), 1 (y) or 2 (z), got {axis}"),
                ));
            }
        }
    }
    let v = shape.volume();
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(
            "shape",
            format!("volume must be finite and > 0, got {v}"),
        ));
    }
    Ok(())
}

/// Checks a config without generating anything; errors name the field and
/// the bad value.
pub fn validate(cfg: &SpecimenConfig) -> Result<(), SpecimenError> {
    match cfg {
        SpecimenConfig::Packing {
            shape,
            count,
            radius_ratio,
            ..
        } => {
            validate_shape(shape)?;
            if *count < 2 {
                return Err(invalid("count", format!("must be >= 2, got {count}")));
            }
            if *count > MAX_PARTICLES {
                return Err(invalid(
                    "count",
                    format!("must be <= {MAX_PARTICLES}, got {count}"),
                ));
            }
            if !(*radius_ratio >= 1.0) {
                return Err(invalid(
                    "radius_ratio",
                    format!("must be >= 1, got {radius_ratio}"),
                ));
            }
            if !(*radius_ratio <= MAX_RADIUS_RATIO) {
                return Err(invalid(
                    "radius_ratio",
                    format!("must be <= {MAX_RADIUS_RATIO}, got {radius_ratio}"),
                ));
            }
        }
        SpecimenConfig::Lattice { shape, spacing, .. } => {
            validate_shape(shape)?;
            check_positive("spacing", *spacing)?;
            let m = shape.min_dimension();
            if !(*spacing <= m) {
                return Err(invalid(
                    "spacing",
                    format!("must not exceed the shape's smallest dimension {m}, got {spacing}"),
                ));
            }
            let est = shape.volume() / (spacing * spacing * spacing);
            if !(est <= MAX_PARTICLES as f64) {
                return Err(invalid(
                    "spacing",
                    format!(
                        "is too small: about {est:.3e} particles (limit {MAX_PARTICLES}), got {spacing}"
                    ),
                ));
            }
        }
        SpecimenConfig::Import { path } => {
            if path.trim().is_empty() {
                return Err(invalid("path", "must not be empty, got \"\""));
            }
        }
    }
    Ok(())
}

/// Solid fraction assumed for the sphere-size estimate of a packing before it is generated
/// (below the ~0.6 a compaction reaches, so the estimate errs towards smaller spheres).
pub const ESTIMATE_FRACTION: f64 = 0.5;

/// What is known of a specimen before a run builds it: exact for lattices (every site is
/// visited, none stored) and imports (the file is read and checked), an estimate for packings
/// (the count is exact; the bounds are the shape's, the radii those of a packing of solid
/// fraction [`ESTIMATE_FRACTION`]).
#[derive(Debug, Clone)]
pub struct Preview {
    /// Number of spheres.
    pub count: usize,
    /// Lower corner of the sphere surfaces' bounding box (m).
    pub bbox_min: Vec3,
    /// Upper corner of the sphere surfaces' bounding box (m).
    pub bbox_max: Vec3,
    /// Smallest radius (m).
    pub rmin: f64,
    /// Largest radius (m).
    pub rmax: f64,
    /// The generating shape; None for imports.
    pub shape: Option<Shape>,
    /// The imported specimen (imports only).
    pub spheres: Option<Specimen>,
    /// False when bounds and radii are estimates (packings).
    pub exact: bool,
}

/// Validates `cfg` and previews its specimen (see [`Preview`]); reads an import from
/// `base_dir`. Its errors are those [`generate`] would give, except the packing estimate.
pub fn preview(cfg: &SpecimenConfig, base_dir: &Path) -> Result<Preview, SpecimenError> {
    validate(cfg)?;
    match cfg {
        SpecimenConfig::Packing {
            shape,
            count,
            radius_ratio: q,
            ..
        } => {
            // E[ρ³] for ρ uniform in [1, q].
            let mean_r3 = if *q > 1.0 {
                (q.powi(4) - 1.0) / (4.0 * (q - 1.0))
            } else {
                1.0
            };
            let s = (ESTIMATE_FRACTION * shape.volume()
                / (4.0 / 3.0 * std::f64::consts::PI * mean_r3 * *count as f64))
                .cbrt();
            Ok(Preview {
                count: *count,
                bbox_min: Vec3::zeros(),
                bbox_max: shape.extent(),
                rmin: s,
                rmax: q * s,
                shape: Some(*shape),
                spheres: None,
                exact: false,
            })
        }
        SpecimenConfig::Lattice {
            shape,
            kind,
            spacing,
        } => {
            let r = 0.5 * spacing;
            let (mut n, mut lo, mut hi) = (
                0usize,
                Vec3::repeat(f64::INFINITY),
                Vec3::repeat(f64::NEG_INFINITY),
            );
            lattice::each_site(shape, *kind, *spacing, |c| {
                n += 1;
                lo = lo.inf(&c.add_scalar(-r));
                hi = hi.sup(&c.add_scalar(r));
            });
            if n == 0 {
                return Err(invalid(
                    "spacing",
                    format!("leaves no {kind:?} lattice site inside the shape, got {spacing}"),
                ));
            }
            Ok(Preview {
                count: n,
                bbox_min: lo,
                bbox_max: hi,
                rmin: r,
                rmax: r,
                shape: Some(*shape),
                spheres: None,
                exact: true,
            })
        }
        SpecimenConfig::Import { path } => {
            let s = read_xyzr(&base_dir.join(path))?;
            Ok(Preview {
                count: s.len(),
                bbox_min: s.bbox_min,
                bbox_max: s.bbox_max,
                rmin: s.rmin(),
                rmax: s.rmax(),
                shape: None,
                spheres: Some(s),
                exact: true,
            })
        }
    }
}

/// Version of the packer's output: raised whenever a change to the `packing` module changes the
/// spheres it places for some input, so that packings cached by an earlier version (the
/// `saxum` packing cache keys on it) are not reused. The test
/// `packing_output_is_that_of_its_version` holds a checksum of one packing per version.
pub const PACKING_VERSION: u32 = 1;

/// Generates (or imports) the specimen described by `cfg`.
///
/// `seed` drives every random choice (ChaCha8), so the same seed gives the
/// same packing bit for bit. `base_dir` is the scene file's folder, against
/// which import paths are resolved.
pub fn generate(
    cfg: &SpecimenConfig,
    seed: u64,
    base_dir: &Path,
) -> Result<Specimen, SpecimenError> {
    validate(cfg)?;
    match cfg {
        SpecimenConfig::Packing {
            shape,
            count,
            radius_ratio,
            compaction,
        } => packing::pack(
            shape,
            *count,
            *radius_ratio,
            compaction.resolve(*count),
            seed,
        ),
        SpecimenConfig::Lattice {
            shape,
            kind,
            spacing,
        } => lattice::lattice(shape, *kind, *spacing),
        SpecimenConfig::Import { path } => read_xyzr(&base_dir.join(path)),
    }
}
