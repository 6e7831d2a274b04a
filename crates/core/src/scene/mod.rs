//! Scene files: one RON file describes a whole run (specimen, method, material, loading,
//! effects, stop rule, outputs, seed).
//!
//! Parsing goes through serde with `deny_unknown_fields`, so a typo is an error; errors carry
//! the file, line and column (from ron), the field path (from `serde_path_to_error`) and the
//! offending value. After parsing, [`Scene::validate`] checks values and cross-field rules; its
//! errors are located in the source by their field path. Config types (`XxxConfig`) are kept
//! separate from the runtime types that solvers build from them.
//!
//! Units are SI (m, kg, s, Pa). Stresses given in a scene (confining pressures) are
//! **compression positive**, as in rock mechanics.

pub mod calibration;
pub mod compare;
mod loading;
pub mod plausible;
pub mod registry;
pub mod study;
mod validate;

pub use loading::{disc_check, find_disc_axis, Axis, LoadingConfig, Rate, ServoConfig};
pub use validate::Validator;

use crate::effect::EffectParams;
use crate::specimen::{Preview, Specimen, SpecimenConfig};
use crate::Solver;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;
use std::path::{Path, PathBuf};

/// A particle method's scene parameters. Each method crate implements it for its
/// configuration type; the scene's `method` is an enum of those types assembled in the facade
/// ([`method_registry!`](crate::method_registry)), which implements it by delegation.
pub trait MethodSpec: Debug + Clone + PartialEq + Serialize + DeserializeOwned {
    /// The method's name as written in reports (lower case).
    fn name(&self) -> &'static str;
    /// Checks the parameters; `path` is the field path of the method (`method`).
    fn validate(&self, v: &mut Validator, path: &str);
    /// Checks that the method can be built on this kind of specimen (errors at `specimen`),
    /// so that a scene that passes the check does not fail at setup on it.
    fn validate_specimen(&self, _specimen: &SpecimenConfig, _v: &mut Validator) {}
    /// Checks that the method can be built on the previewed specimen (its count, bounds,
    /// radii, and the spheres of an import); `path` is the field path of the method.
    fn validate_geometry(&self, _g: &Preview, _v: &mut Validator, _path: &str) {}
    /// True when the method runs this effect: it registered the effect's type, or the effect
    /// is a body effect ([`crate::effect::EffectKind::Body`]).
    fn accepts(&self, effect: &dyn EffectParams) -> bool;
    /// A P-wave-like modulus of the material (Pa), for servo gain bounds.
    fn modulus(&self) -> f64;
    /// Builds the solver on `specimen` with particles of `density` (kg/m³), the scene's
    /// effects (in scene order) and seed.
    fn build(
        &self,
        specimen: &Specimen,
        density: f64,
        effects: &[&dyn EffectParams],
        seed: u64,
    ) -> Result<Box<dyn Solver>, String>;
}

/// Assembles the scene's method enum from the methods' configuration types, one
/// `Variant(path::Config)` per line (written in scenes as `method: Variant((...))`), and
/// implements [`MethodSpec`] for it by delegation.
#[macro_export]
macro_rules! method_registry {
    ($(#[$m:meta])* $vis:vis enum $name:ident { $( $(#[$vm:meta])* $var:ident ( $ty:ty ) ),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq, ::serde::Serialize, ::serde::Deserialize)]
        $vis enum $name { $( $(#[$vm])* $var($ty) ),* }

        impl $crate::scene::MethodSpec for $name {
            fn name(&self) -> &'static str {
                match self { $( $name::$var(c) => c.name() ),* }
            }
            fn validate(&self, v: &mut $crate::scene::Validator, path: &str) {
                match self { $( $name::$var(c) => c.validate(v, &format!("{path}.{}", stringify!($var))) ),* }
            }
            fn validate_specimen(&self, s: &$crate::specimen::SpecimenConfig, v: &mut $crate::scene::Validator) {
                match self { $( $name::$var(c) => c.validate_specimen(s, v) ),* }
            }
            fn validate_geometry(&self, g: &$crate::specimen::Preview, v: &mut $crate::scene::Validator, path: &str) {
                match self { $( $name::$var(c) => c.validate_geometry(g, v, &format!("{path}.{}", stringify!($var))) ),* }
            }
            fn accepts(&self, e: &dyn $crate::effect::EffectParams) -> bool {
                match self { $( $name::$var(c) => c.accepts(e) ),* }
            }
            fn modulus(&self) -> f64 {
                match self { $( $name::$var(c) => c.modulus() ),* }
            }
            fn build(
                &self,
                specimen: &$crate::specimen::Specimen,
                density: f64,
                effects: &[&dyn $crate::effect::EffectParams],
                seed: u64,
            ) -> ::std::result::Result<::std::boxed::Box<dyn $crate::Solver>, ::std::string::String> {
                match self { $( $name::$var(c) => c.build(specimen, density, effects, seed) ),* }
            }
        }
    };
}

/// One entry of a scene's effect list: an enum of the registered effect types
/// ([`effect_registry!`](crate::effect_registry)).
pub trait EffectEntry: Debug + Clone + PartialEq + Serialize + DeserializeOwned {
    /// The entry's parameters.
    fn params(&self) -> &dyn EffectParams;
}

/// Smallest accepted density (kg/m³).
pub const MIN_DENSITY: f64 = 1e-3;
/// Largest accepted density (kg/m³): a rock's density scaled by up to 1e11 (mass scaling).
pub const MAX_DENSITY: f64 = 1e15;

/// A complete scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "M: MethodSpec, E: EffectEntry")]
pub struct Scene<M, E> {
    /// Short name, used for the default output folder.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Seed that fixes every random choice (packing, heterogeneity).
    pub seed: u64,
    /// The specimen.
    pub specimen: SpecimenConfig,
    /// Material properties shared by every method.
    pub material: MaterialConfig,
    /// The particle method and its parameters.
    pub method: M,
    /// The test type and its boundary conditions.
    pub loading: LoadingConfig,
    /// Optional physics and numerical treatments; only listed effects run.
    #[serde(default)]
    pub effects: Vec<E>,
    /// When the run ends.
    pub stop: StopConfig,
    /// What the run writes.
    #[serde(default)]
    pub output: OutputConfig,
}

/// Material properties shared by every method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Density of the solid (kg/m³); every method's particles carry it.
    pub density: f64,
}

/// Stop rule: the run ends at the first condition met.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopConfig {
    /// Stop at this axial strain magnitude (compression or extension, dimensionless).
    #[serde(default)]
    pub max_strain: Option<f64>,
    /// After the peak, stop when the axial stress falls below this fraction of the peak
    /// (0.2 = an 80% post-peak drop).
    #[serde(default)]
    pub post_peak_fraction: Option<f64>,
    /// Hard limit on the number of steps.
    pub max_steps: u64,
    /// Stop at this simulated time (s).
    #[serde(default)]
    pub max_time: Option<f64>,
}

/// Output settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Output folder; relative paths are relative to the working directory. Default
    /// `runs/<name>`.
    #[serde(default)]
    pub dir: Option<String>,
    /// Write a row of `curve.csv` every this many steps.
    #[serde(default = "default_curve_every")]
    pub curve_every: u64,
    /// Write a VTU snapshot (particles and bonds) every this many steps (0 = only the final one;
    /// None = no snapshots).
    #[serde(default)]
    pub snapshot_every: Option<u64>,
    /// Keep displacement snapshots every this many steps for incremental strain fields
    /// (seed 001 used 10,000 iterations).
    #[serde(default)]
    pub strain_every: Option<u64>,
    /// Write the crack log (`cracks.csv`).
    #[serde(default = "yes")]
    pub cracks: bool,
    /// Render the plots at the end of the run.
    #[serde(default = "yes")]
    pub plots: bool,
}

fn default_curve_every() -> u64 {
    100
}
fn yes() -> bool {
    true
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            dir: None,
            curve_every: default_curve_every(),
            snapshot_every: None,
            strain_every: None,
            cracks: true,
            plots: true,
        }
    }
}

/// A scene error located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file.
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub col: usize,
    /// Dotted field path (`method.<Variant>.young`), empty when the error is not in a field.
    pub field: String,
    /// What is wrong, with the bad value.
    pub message: String,
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}: ", self.file, self.line, self.col)?;
        if !self.field.is_empty() {
            write!(f, "field `{}`: ", self.field)?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for SceneError {}

impl SceneError {
    /// An error without a place in the text (unreadable file, a `--set` argument): line and
    /// column 0.
    pub fn unlocated(
        file: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError {
            file: file.into(),
            line: 0,
            col: 0,
            field: field.into(),
            message: message.into(),
        }
    }
}

/// A scene with the file it came from.
#[derive(Debug, Clone)]
pub struct LoadedScene<M, E> {
    /// The parsed and validated scene.
    pub scene: Scene<M, E>,
    /// The file path.
    pub path: PathBuf,
    /// Its folder, against which relative paths in the scene (imports) resolve.
    pub base_dir: PathBuf,
    /// The source text.
    pub text: String,
    /// Plausibility warnings, located like errors ([`plausible`]).
    pub warnings: Vec<SceneError>,
}

/// Reads, parses and validates a scene file.
pub fn load<M: MethodSpec, E: EffectEntry>(path: &Path) -> Result<LoadedScene<M, E>, SceneError> {
    load_with(path, &[])
}

/// Reads a scene file, applies `--set path=value` overrides, parses and validates it.
pub fn load_with<M: MethodSpec, E: EffectEntry>(
    path: &Path,
    sets: &[String],
) -> Result<LoadedScene<M, E>, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::unlocated(
            path.display().to_string(),
            String::new(),
            format!("cannot read the scene file: {e}"),
        )
    })?;
    load_text_with(text, path, sets)
}

/// As [`load_with`], on the scene text `text` of the file `path` (which names it in errors and
/// whose folder relative paths in the scene resolve against; the file is not read).
pub fn load_text_with<M: MethodSpec, E: EffectEntry>(
    text: String,
    path: &Path,
    sets: &[String],
) -> Result<LoadedScene<M, E>, SceneError> {
    let file = path.display().to_string();
    // Editors may write a UTF-8 byte-order mark; it is not part of the scene.
    let text = match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    };
    let mut scene = parse(&text, &file)?;
    if !sets.is_empty() {
        // Overrides of fields written in the file edit the text (any RON value, enums
        // included) and re-parse it; the others go through the serialised scene.
        for set in sets {
            let err = |field: &str, message: String| {
                SceneError::unlocated(format!("{file} (--set)"), field.to_string(), message)
            };
            // A malformed argument is located at the flag itself.
            let Some((field, value)) = set.split_once('=') else {
                return Err(err("--set", format!("expected PATH=VALUE, got `{set}`")));
            };
            if field.trim().is_empty() {
                return Err(err(
                    "--set",
                    format!("the field path before `=` is empty in `{set}`"),
                ));
            }
            validate::single_value(value).map_err(|message| err(field.trim(), message))?;
        }
        let (edited, rest) = validate::apply_sets_text(&text, sets);
        if edited != text {
            scene = parse(&edited, &format!("{file} (with --set {})", sets.join(" ")))?;
        }
        if !rest.is_empty() {
            scene = validate::apply_sets(scene, &rest, &file)?;
        }
    }
    let base_dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let (edited, _) = validate::apply_sets_text(&text, sets);
    let warnings = check_geometry(&scene, &base_dir, &edited, &file)?;
    Ok(LoadedScene {
        scene,
        path: path.to_path_buf(),
        base_dir,
        text,
        warnings,
    })
}

/// Previews the specimen of a parsed scene (reading an import from `base_dir`) and runs the
/// checks that depend on it ([`Scene::validate_geometry`]); returns the plausibility warnings
/// of the whole scene. Errors and warnings are located in `text`.
pub fn check_geometry<M: MethodSpec, E: EffectEntry>(
    scene: &Scene<M, E>,
    base_dir: &Path,
    text: &str,
    file: &str,
) -> Result<Vec<SceneError>, SceneError> {
    let located = |field: String, message: String| {
        let (line, col) = validate::locate(text, &field);
        SceneError {
            file: file.to_string(),
            line,
            col,
            field,
            message,
        }
    };
    let g = crate::specimen::preview(&scene.specimen, base_dir).map_err(|e| {
        let field = match &e {
            crate::specimen::SpecimenError::InvalidConfig { field, .. } => {
                format!("specimen.{}.{field}", variant_of(&scene.specimen))
            }
            _ => specimen_field(&scene.specimen).to_string(),
        };
        let message = match e {
            crate::specimen::SpecimenError::InvalidConfig { reason, .. } => reason,
            e => e.to_string(),
        };
        located(field, message)
    })?;
    let mut v = Validator::default();
    scene.validate_geometry(&g, &mut v);
    if let Some((field, message)) = v.errors.into_iter().next() {
        return Err(located(field, message));
    }
    let mut all = Validator::default();
    scene.validate(&mut all);
    Ok(all
        .warnings
        .into_iter()
        .chain(v.warnings)
        .map(|(f, m)| located(f, m))
        .collect())
}

/// Parses and validates scene text; `file` names it in errors.
pub fn parse<M: MethodSpec, E: EffectEntry>(
    text: &str,
    file: &str,
) -> Result<Scene<M, E>, SceneError> {
    let scene = validate::deserialize(text, file)?;
    let mut v = Validator::default();
    scene.validate(&mut v);
    validate::first_error(v, text, file, validate::locate)?;
    Ok(scene)
}

fn validate_shape(shape: &crate::specimen::Shape, v: &mut Validator, p: &str) {
    use crate::specimen::Shape;
    match shape {
        Shape::Box { size } => {
            for (k, x) in size.iter().enumerate() {
                v.positive(&format!("{p}.Box.size[{k}]"), *x);
            }
        }
        Shape::Cylinder {
            radius,
            height,
            axis,
        } => {
            v.positive(&format!("{p}.Cylinder.radius"), *radius);
            v.positive(&format!("{p}.Cylinder.height"), *height);
            v.check(&format!("{p}.Cylinder.axis"), *axis < 3, || {
                format!("must be 0, 1 or 2, got {axis}")
            });
        }
    }
}

fn validate_specimen(s: &SpecimenConfig, v: &mut Validator) {
    match s {
        SpecimenConfig::Packing {
            shape,
            count,
            radius_ratio,
            ..
        } => {
            validate_shape(shape, v, "specimen.Packing.shape");
            v.check("specimen.Packing.count", *count >= 2, || {
                format!("must be >= 2, got {count}")
            });
            v.check(
                "specimen.Packing.radius_ratio",
                radius_ratio.is_finite() && *radius_ratio >= 1.0 && *radius_ratio <= 10.0,
                || format!("must be in [1, 10], got {radius_ratio}"),
            );
        }
        SpecimenConfig::Lattice { shape, spacing, .. } => {
            validate_shape(shape, v, "specimen.Lattice.shape");
            v.positive("specimen.Lattice.spacing", *spacing);
        }
        SpecimenConfig::Import { path } => {
            v.check("specimen.Import.path", !path.trim().is_empty(), || {
                "must not be empty".into()
            });
        }
    }
    // The limits generation applies beyond the ones above (particle count, spacing against
    // the shape, finite volume).
    if v.errors.is_empty() {
        if let Err(crate::specimen::SpecimenError::InvalidConfig { field, reason }) =
            crate::specimen::validate(s)
        {
            v.check(
                &format!("specimen.{}.{field}", variant_of(s)),
                false,
                || reason,
            );
        }
    }
}

fn variant_of(s: &SpecimenConfig) -> &'static str {
    match s {
        SpecimenConfig::Packing { .. } => "Packing",
        SpecimenConfig::Lattice { .. } => "Lattice",
        SpecimenConfig::Import { .. } => "Import",
    }
}

/// Field of the specimen a geometric error is reported at: the import path, the lattice
/// spacing, or the packing count.
fn specimen_field(s: &SpecimenConfig) -> &'static str {
    match s {
        SpecimenConfig::Packing { .. } => "specimen.Packing.count",
        SpecimenConfig::Lattice { .. } => "specimen.Lattice.spacing",
        SpecimenConfig::Import { .. } => "specimen.Import.path",
    }
}

impl<M: MethodSpec, E: EffectEntry> Scene<M, E> {
    /// Checks values and cross-field rules, pushing `(field path, message)` errors.
    pub fn validate(&self, v: &mut Validator) {
        v.check("name", !self.name.trim().is_empty(), || {
            "must not be empty".into()
        });
        // The name is the default run folder `runs/<name>`: one plain folder name.
        let n = &self.name;
        let plain =
            !(n == "." || n == ".." || n.chars().any(|c| c == '/' || c == '\\' || c.is_control()));
        v.check("name", plain, || {
            format!("must be a single folder name (no `/`, `\\`, `.` or `..`), got {n:?}")
        });
        let rho = self.material.density;
        v.check(
            "material.density",
            rho.is_finite() && (MIN_DENSITY..=MAX_DENSITY).contains(&rho),
            || {
                format!(
                    "must be in [{MIN_DENSITY:e}, {MAX_DENSITY:e}] kg/m³ (beyond, particle \
                     masses and the time step under- or overflow; mass scaling stays inside), \
                     got {rho:e}"
                )
            },
        );
        v.plausible(&plausible::DENSITY, "material.density", rho);
        validate_specimen(&self.specimen, v);
        self.method.validate(v, "method");
        self.method.validate_specimen(&self.specimen, v);
        self.loading.validate(v, "loading");
        for (k, e) in self.effects.iter().enumerate() {
            let p = format!("effects[{k}]");
            let e = e.params();
            e.validate(v, &p);
            let dup = self.effects[..k]
                .iter()
                .any(|o| o.params().name() == e.name());
            v.check(&p, !dup, || format!("effect {} is listed twice", e.name()));
            v.check(&p, self.method.accepts(e), || {
                format!(
                    "effect {} does not apply to the {} method",
                    e.name(),
                    self.method.name()
                )
            });
        }
        if let Some(s) = self.stop.max_strain {
            v.positive("stop.max_strain", s);
        }
        if let Some(f) = self.stop.post_peak_fraction {
            v.check("stop.post_peak_fraction", f > 0.0 && f < 1.0, || {
                format!("must be in (0, 1), got {f}")
            });
        }
        if let Some(t) = self.stop.max_time {
            v.positive("stop.max_time", t);
        }
        v.check("stop.max_steps", self.stop.max_steps > 0, || {
            "must be > 0, got 0".into()
        });
        v.check("output.curve_every", self.output.curve_every > 0, || {
            "must be > 0, got 0".into()
        });
        if let Some(k) = self.output.strain_every {
            v.check("output.strain_every", k > 0, || "must be > 0, got 0".into());
        }
    }

    /// Checks what depends on the specimen itself, on its [`Preview`]: a packing whose
    /// spheres cannot fill the shape, the test's needs (a disc for the Brazilian test, grips
    /// that leave a gauge section and hold particles) and the method's
    /// ([`MethodSpec::validate_geometry`]).
    pub fn validate_geometry(&self, g: &Preview, v: &mut Validator) {
        let sp = specimen_field(&self.specimen);
        v.check(sp, g.count >= 2, || {
            format!(
                "the specimen holds {} sphere(s); at least 2 are needed",
                g.count
            )
        });
        if let (SpecimenConfig::Packing { count, .. }, Some(shape)) = (&self.specimen, &g.shape) {
            let m = shape.min_dimension();
            v.check(sp, 2.0 * g.rmax <= m, || {
                format!(
                    "{count} spheres are too few to fill the shape: at a solid fraction of {} \
                     the largest would be {:.4e} m wide, more than the shape's smallest \
                     dimension {m:.4e} m (raise count or change the shape), got {count}",
                    crate::specimen::ESTIMATE_FRACTION,
                    2.0 * g.rmax
                )
            });
        }
        let extent = g.bbox_max - g.bbox_min;
        match &self.loading {
            LoadingConfig::DirectTension { axis, grip, .. } => {
                let (a, f) = (axis.index(), "loading.DirectTension.grip");
                let length = extent[a];
                v.check(f, length - 2.0 * grip >= 2.0 * g.rmax, || {
                    format!(
                        "the two grips must leave a gauge section of at least one sphere \
                         diameter ({:.4e} m) of the specimen length {length:.4e} m along \
                         {axis:?}, got {grip}",
                        2.0 * g.rmax
                    )
                });
                match &g.spheres {
                    Some(sp) => {
                        let (lo, hi) = (g.bbox_min[a], g.bbox_max[a]);
                        let low = sp.centers.iter().any(|c| c[a] <= lo + grip);
                        let high = sp.centers.iter().any(|c| c[a] >= hi - grip);
                        v.check(f, low && high, || {
                            format!(
                                "no sphere centre lies within the grip of the {} end face along \
                                 {axis:?}, got {grip}",
                                if low { "high" } else { "low" }
                            )
                        });
                    }
                    None => v.check(f, *grip >= g.rmax, || {
                        format!(
                            "must be at least the largest sphere radius ({:.4e} m) so that the \
                             grip layers hold sphere centres, got {grip}",
                            g.rmax
                        )
                    }),
                }
            }
            LoadingConfig::Brazilian {
                axis, disc_axis, ..
            } => {
                let (a, d) = (axis.index(), disc_axis.map(Axis::index));
                let f = "loading.Brazilian";
                match (&g.spheres, &g.shape) {
                    (Some(sp), _) => {
                        if let Err(e) =
                            find_disc_axis(&sp.centers, &sp.radii, &g.bbox_min, &g.bbox_max, a, d)
                        {
                            v.check(f, false, || {
                                format!("the Brazilian test needs a disc specimen: {e}")
                            });
                        }
                    }
                    (None, Some(crate::specimen::Shape::Cylinder { axis: c, .. })) => {
                        v.check(f, *c != a && d.is_none_or(|d| d == *c), || {
                            format!(
                                "the Brazilian test loads a disc across a diameter: the \
                                 cylinder's axis ({c}) must differ from the loading axis \
                                 ({axis:?}) and match disc_axis when given ({disc_axis:?})"
                            )
                        });
                    }
                    (None, _) => v.check(f, false, || {
                        "the Brazilian test needs a disc specimen: a Cylinder shape (a box \
                         fills the corners of the disc)"
                            .into()
                    }),
                }
            }
            _ => {}
        }
        self.method.validate_geometry(g, v, "method");
        // The platen speed against the P-wave speed of the material.
        let cp = (self.method.modulus() / self.material.density).sqrt();
        let rate = match &self.loading {
            LoadingConfig::Uniaxial { rate, axis, .. }
            | LoadingConfig::Triaxial { rate, axis, .. }
            | LoadingConfig::DirectTension { rate, axis, .. }
            | LoadingConfig::Brazilian { rate, axis, .. } => Some((*rate, axis.index())),
            LoadingConfig::TrueTriaxial { rate, axis1, .. } => Some((*rate, axis1.index())),
            _ => None,
        };
        if let (Some((rate, a)), true) = (rate, cp > 0.0) {
            let (speed, form) = match rate {
                Rate::Velocity(x) => (x, format!("Velocity({x})")),
                Rate::StrainRate(x) => (0.5 * x * extent[a], format!("StrainRate({x})")),
            };
            if let Some(w) = plausible::PLATEN_SPEED.warning(speed / cp) {
                v.warnings.push((
                    format!("loading.{}.rate", self.loading.variant()),
                    format!(
                        "{form}: a platen speed of {speed:.4e} m/s against a P-wave speed of \
                         {cp:.4e} m/s; the ratio {w}"
                    ),
                ));
            }
        }
    }

    /// The output folder of this scene (the `--out` override wins).
    pub fn output_dir(&self, out: Option<&Path>) -> PathBuf {
        match (out, &self.output.dir) {
            (Some(o), _) => o.to_path_buf(),
            (None, Some(d)) => PathBuf::from(d),
            (None, None) => PathBuf::from("runs").join(&self.name),
        }
    }

    /// The scene as pretty RON (the resolved scene written into each run folder).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default().struct_names(true))
            .unwrap_or_else(|e| format!("// cannot serialise the scene: {e}"))
    }
}
