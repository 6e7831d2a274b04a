//! Compare files: one specimen, one material, one loading and one stop rule, run under two or
//! more method blocks (`saxum compare`).
//!
//! ```ron
//! Compare(
//!     name: "cube",
//!     seed: 3,
//!     specimen: Packing(shape: Box(size: (0.1, 0.1, 0.1)), count: 2000, radius_ratio: 2.0),
//!     material: (density: 3000.0),
//!     loading: Uniaxial(axis: Y, rate: StrainRate(0.5)),
//!     stop: (max_strain: 0.03, post_peak_fraction: 0.5, max_steps: 1000000),
//!     output: (strain_every: 2000),
//!     methods: [
//!         (label: "dem", method: Dem((...)), effects: [Rotation, LocalDamping(lambda: 0.4)]),
//!         (label: "gpd", method: Gpd((...)), effects: [KernelCorrection]),
//!     ],
//! )
//! ```
//!
//! Each block expands to a complete [`Scene`] named `<name>-<label>` that shares every field
//! but `method`, `effects` and `description`; each expanded scene is validated as a scene file
//! would be, and its errors are located at `methods[k]....` in the compare file.

use super::validate;
use super::{
    EffectEntry, LoadingConfig, MaterialConfig, MethodSpec, OutputConfig, Scene, SceneError,
    StopConfig, Validator,
};
use crate::specimen::SpecimenConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One method block of a compare file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "M: MethodSpec, E: EffectEntry")]
pub struct MethodBlock<M, E> {
    /// Short label: the run's sub-folder and its column in the report.
    pub label: String,
    /// Free text (the expanded scene's description).
    #[serde(default)]
    pub description: String,
    /// The particle method and its parameters.
    pub method: M,
    /// The method's effects.
    #[serde(default)]
    pub effects: Vec<E>,
}

/// A compare file (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "M: MethodSpec, E: EffectEntry")]
pub struct Compare<M, E> {
    /// Short name: the default output folder `runs/<name>`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Seed shared by every method (packing, heterogeneity).
    pub seed: u64,
    /// The one specimen.
    pub specimen: SpecimenConfig,
    /// Material properties shared by every method.
    pub material: MaterialConfig,
    /// The one loading.
    pub loading: LoadingConfig,
    /// The stop rule of every run.
    pub stop: StopConfig,
    /// Outputs of every run (`dir` is the comparison's folder).
    #[serde(default)]
    pub output: OutputConfig,
    /// Two or more method blocks.
    pub methods: Vec<MethodBlock<M, E>>,
}

/// A compare file with the file it came from.
#[derive(Debug, Clone)]
pub struct LoadedCompare<M, E> {
    /// The parsed and validated comparison.
    pub compare: Compare<M, E>,
    /// The file path.
    pub path: PathBuf,
    /// Its folder, against which relative paths (imports) resolve.
    pub base_dir: PathBuf,
}

impl<M: MethodSpec, E: EffectEntry> Compare<M, E> {
    /// The scene of method block `k`.
    pub fn scene(&self, k: usize) -> Scene<M, E> {
        let b = &self.methods[k];
        Scene {
            name: format!("{}-{}", self.name, b.label),
            description: if b.description.is_empty() {
                self.description.clone()
            } else {
                b.description.clone()
            },
            seed: self.seed,
            specimen: self.specimen.clone(),
            material: self.material.clone(),
            method: b.method.clone(),
            loading: self.loading.clone(),
            effects: b.effects.clone(),
            stop: self.stop.clone(),
            output: OutputConfig {
                dir: None,
                ..self.output.clone()
            },
        }
    }

    /// The scenes of every block, in order.
    pub fn scenes(&self) -> Vec<Scene<M, E>> {
        (0..self.methods.len()).map(|k| self.scene(k)).collect()
    }

    /// Checks the comparison: the name, two or more blocks with distinct plain labels, and each
    /// expanded scene (its errors reported at `methods[k].…` for the block's own fields).
    pub fn validate(&self, v: &mut Validator) {
        let plain = |s: &str| {
            !(s.trim().is_empty()
                || s == "."
                || s == ".."
                || s.chars().any(|c| c == '/' || c == '\\' || c.is_control()))
        };
        v.check("name", plain(&self.name), || {
            format!(
                "must be a single folder name (no `/`, `\\`, `.` or `..`), got {:?}",
                self.name
            )
        });
        v.check("methods", self.methods.len() >= 2, || {
            format!(
                "a comparison needs two or more method blocks, got {}",
                self.methods.len()
            )
        });
        for (k, b) in self.methods.iter().enumerate() {
            let p = format!("methods[{k}].label");
            v.check(&p, plain(&b.label), || {
                format!("must be a single folder name, got {:?}", b.label)
            });
            let dup = self.methods[..k].iter().any(|o| o.label == b.label);
            v.check(&p, !dup, || format!("label {:?} is used twice", b.label));
            let mut sv = Validator::default();
            self.scene(k).validate(&mut sv);
            for (field, msg) in sv.errors {
                let own = field.starts_with("method") || field.starts_with("effects");
                let field = if own {
                    format!("methods[{k}].{field}")
                } else if field == "name" {
                    "name".to_string()
                } else {
                    field
                };
                if !v.errors.iter().any(|(f, m)| *f == field && *m == msg) {
                    v.errors.push((field, msg));
                }
            }
        }
    }

    /// The output folder of the comparison (the `--out` override wins).
    pub fn output_dir(&self, out: Option<&Path>) -> PathBuf {
        match (out, &self.output.dir) {
            (Some(o), _) => o.to_path_buf(),
            (None, Some(d)) => PathBuf::from(d),
            (None, None) => PathBuf::from("runs").join(&self.name),
        }
    }
}

/// Parses and validates compare-file text; `file` names it in errors.
pub fn parse_compare<M: MethodSpec, E: EffectEntry>(
    text: &str,
    file: &str,
) -> Result<Compare<M, E>, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let c: Compare<M, E> = validate::deserialize_as(text, file)?;
    let mut v = Validator::default();
    c.validate(&mut v);
    validate::first_error(v, text, file, validate::locate)?;
    Ok(c)
}

/// Reads a compare file and applies overrides: `path=value` sets a shared field (`loading.sigma2=40e6`)
/// in the file's text, `LABEL.path=value` a field of one method block (`gpd.method.young=20e9`).
pub fn load_compare<M: MethodSpec, E: EffectEntry>(
    path: &Path,
    sets: &[String],
) -> Result<LoadedCompare<M, E>, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::unlocated(
            file.clone(),
            String::new(),
            format!("cannot read the compare file: {e}"),
        )
    })?;
    let mut compare: Compare<M, E> = parse_compare(&text, &file)?;
    if !sets.is_empty() {
        // Block overrides are written as `label.path`; the label picks the block.
        let mut shared = Vec::new();
        let mut per_block: Vec<Vec<String>> = vec![Vec::new(); compare.methods.len()];
        for s in sets {
            let (field, value) = s.split_once('=').ok_or_else(|| {
                SceneError::unlocated(
                    format!("{file} (--set)"),
                    s.clone(),
                    format!("expected path=value, got `{s}`"),
                )
            })?;
            validate::single_value(value).map_err(|message| {
                SceneError::unlocated(format!("{file} (--set)"), field.trim().to_string(), message)
            })?;
            let field = field.trim();
            let (head, tail) = field.split_once('.').unwrap_or((field, ""));
            match compare.methods.iter().position(|b| b.label == head) {
                Some(_) if tail.is_empty() => {
                    return Err(SceneError {
                        file: format!("{file} (--set)"),
                        line: 0,
                        col: 0,
                        field: field.to_string(),
                        message: format!(
                            "`{head}` is a method block: name one of its fields, e.g. `{head}.method.young`"
                        ),
                    })
                }
                Some(k) => per_block[k].push(format!("{tail}={value}")),
                None => shared.push(s.clone()),
            }
        }
        if !shared.is_empty() {
            let (edited, rest) = validate::apply_sets_text(&text, &shared);
            if let Some(r) = rest.first() {
                return Err(SceneError {
                    file: format!("{file} (--set)"),
                    line: 0,
                    col: 0,
                    field: r.split('=').next().unwrap_or("").to_string(),
                    message: "no such field written in the compare file (shared overrides \
                              must name a field of the file; prefix a method block's label \
                              for its own fields, e.g. `gpd.method.young=20e9`)"
                        .into(),
                });
            }
            compare = parse_compare(
                &edited,
                &format!("{file} (with --set {})", shared.join(" ")),
            )?;
        }
        for (k, s) in per_block.iter().enumerate() {
            if s.is_empty() {
                continue;
            }
            let scene = validate::apply_sets(compare.scene(k), s, &file)?;
            compare.methods[k].method = scene.method;
            compare.methods[k].effects = scene.effects;
        }
        let mut v = Validator::default();
        compare.validate(&mut v);
        if let Some((field, message)) = v.errors.into_iter().next() {
            return Err(SceneError {
                file: format!("{file} (--set)"),
                line: 0,
                col: 0,
                field,
                message,
            });
        }
    }
    let base_dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    Ok(LoadedCompare {
        compare,
        path: path.to_path_buf(),
        base_dir,
    })
}

/// The first shared field in which two scenes differ (seed, specimen, material, loading,
/// stop), with both values written out; None when they share them all.
pub fn shared_difference<M: MethodSpec, E: EffectEntry>(
    a: &Scene<M, E>,
    b: &Scene<M, E>,
) -> Option<(&'static str, String, String)> {
    if a.seed != b.seed {
        return Some(("seed", a.seed.to_string(), b.seed.to_string()));
    }
    if a.specimen != b.specimen {
        return Some(("specimen", ron(&a.specimen), ron(&b.specimen)));
    }
    if a.material != b.material {
        return Some(("material", ron(&a.material), ron(&b.material)));
    }
    if a.loading != b.loading {
        return Some(("loading", ron(&a.loading), ron(&b.loading)));
    }
    if a.stop != b.stop {
        return Some(("stop", ron(&a.stop), ron(&b.stop)));
    }
    None
}

/// A value written as one-line RON.
fn ron<T: Serialize>(x: &T) -> String {
    ron::ser::to_string(x).unwrap_or_else(|e| format!("<{e}>"))
}
