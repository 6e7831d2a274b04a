//! Study files: a base scene (or compare file) and axes of overrides, expanded into the
//! variants that `saxum sweep` runs.
//!
//! ```ron
//! Study(
//!     name: "dem-tensile",
//!     base: "../andesite-ucs-dem-smoke.ron",      // relative to the study file
//!     sets: ["stop.max_strain=0.01"],             // applied to every variant
//!     axes: [
//!         Set(path: "method.tensile_strength", values: ["5e6", "10e6", "20e6"]),
//!         Effects(lists: [[Rotation], [Rotation, LocalDamping(lambda: 0.4)]]),
//!     ],
//!     combine: Grid,                              // or Zip, OneAtATime
//! )
//! ```
//!
//! A `Set` axis takes `--set` values (RON text, as on the command line); an `Effects` axis
//! replaces the effect list (of one method block, `block: "dem"`, when the base is a compare
//! file). `Grid` runs every combination, the first axis varying slowest; `Zip` runs the k-th
//! value of every axis together (all axes of one length); `OneAtATime` runs the base scene
//! first, then each value of each axis alone with every other axis left at the base (an
//! ablation study: 1 + Σ axis lengths runs). Variant `k` gets the folder name
//! `KKKK-path=value_path=value` ([`Variant::folder`]; `0000-base` for the base of a
//! `OneAtATime` study), stable for a given study file.

use super::validate;
use super::{EffectEntry, SceneError, Validator};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Combine {
    /// Every combination (the first axis varies slowest).
    #[default]
    Grid,
    /// The k-th value of every axis together; every axis has the same length.
    Zip,
    /// The base scene (variant 0), then each value of each axis alone, every other axis left
    /// as the base has it: the runs of an ablation study, each compared with the base.
    OneAtATime,
}

/// One axis of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "E: EffectEntry")]
pub enum StudyAxis<E> {
    /// A `--set` path and its values (RON text each, `"15e9"`, `"Velocity(0.05)"`).
    Set {
        /// Dotted field path, as for `--set` (`method.young`; `LABEL.method.young` for one
        /// block of a compare file).
        path: String,
        /// The values, in order.
        values: Vec<String>,
    },
    /// Effect lists: each replaces the scene's `effects`.
    Effects {
        /// The method block whose effects it replaces, when the base is a compare file.
        #[serde(default)]
        block: String,
        /// The lists, in order (`[]` runs no effect).
        lists: Vec<Vec<E>>,
    },
}

impl<E: EffectEntry> StudyAxis<E> {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            StudyAxis::Set { values, .. } => values.len(),
            StudyAxis::Effects { lists, .. } => lists.len(),
        }
    }

    /// True when the axis has no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis name in tables and folder names: the set path, or `effects`
    /// (`LABEL.effects`).
    pub fn key(&self) -> String {
        match self {
            StudyAxis::Set { path, .. } => path.trim().to_string(),
            StudyAxis::Effects { block, .. } if block.is_empty() => "effects".into(),
            StudyAxis::Effects { block, .. } => format!("{block}.effects"),
        }
    }

    /// Value `k` as written in the table: the set value, or the effect list in one-line RON.
    pub fn value_text(&self, k: usize) -> String {
        match self {
            StudyAxis::Set { values, .. } => values[k].trim().to_string(),
            StudyAxis::Effects { lists, .. } => {
                ron::ser::to_string(&lists[k]).unwrap_or_else(|e| format!("<{e}>"))
            }
        }
    }

    /// Value `k` in a folder name: the set value, or the effect names joined by `+`
    /// (`none` for the empty list).
    fn value_short(&self, k: usize) -> String {
        match self {
            StudyAxis::Set { values, .. } => values[k].trim().to_string(),
            StudyAxis::Effects { lists, .. } if lists[k].is_empty() => "none".into(),
            StudyAxis::Effects { lists, .. } => lists[k]
                .iter()
                .map(|e| e.params().name())
                .collect::<Vec<_>>()
                .join("+"),
        }
    }

    /// Field path of value `k` in the study file (`axes[a].values[k]`).
    pub fn value_field(&self, a: usize, k: usize) -> String {
        match self {
            StudyAxis::Set { .. } => format!("axes[{a}].values[{k}]"),
            StudyAxis::Effects { .. } => format!("axes[{a}].lists[{k}]"),
        }
    }
}

/// Output settings of a study.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyOutput {
    /// The study folder (default `runs/<name>`); relative to the working directory.
    #[serde(default)]
    pub dir: Option<String>,
}

/// A study file (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "E: EffectEntry")]
pub struct Study<E> {
    /// Short name: the default folder `runs/<name>`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The base scene or compare file, relative to the study file.
    pub base: String,
    /// `--set` overrides applied to every variant, before the axes.
    #[serde(default)]
    pub sets: Vec<String>,
    /// The axes (one or more).
    pub axes: Vec<StudyAxis<E>>,
    /// How the axes combine.
    #[serde(default)]
    pub combine: Combine,
    /// An accuracy–cost study (`OneAtATime` only): each axis is a knob whose values are
    /// listed from the cheapest to the most accurate; every run's E, peak and band angle are
    /// compared with the run of its knob's last value (the reference), against its wall time
    /// and particle-steps (the `Accuracy and cost` section of `study.md`, the Pareto figure).
    #[serde(default)]
    pub accuracy_cost: bool,
    /// Where the study writes.
    #[serde(default)]
    pub output: StudyOutput,
}

/// One variant of a study: one value per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant<E> {
    /// Its number (0-based, the order of [`Study::variants`]).
    pub index: usize,
    /// The value index taken on each axis (`None`: the axis is left as the base has it,
    /// only under [`Combine::OneAtATime`]).
    pub choice: Vec<Option<usize>>,
    /// The study's `sets` followed by this variant's `Set` overrides.
    pub sets: Vec<String>,
    /// Effect lists to install: (block label, `""` for a scene; list).
    pub effects: Vec<(String, Vec<E>)>,
    /// (axis key, value text) per axis, for the table (`base` for an axis left as the base
    /// has it).
    pub overrides: Vec<(String, String)>,
}

/// Longest folder name [`Variant::folder`] writes (bytes), well inside the usual 255.
const MAX_FOLDER: usize = 120;

impl<E: EffectEntry> Variant<E> {
    /// The variant's folder name: `KKKK-key=value_key=value`, with every character outside
    /// `[A-Za-z0-9._=+-]` written `_` and the name cut at 120 bytes (the number keeps it
    /// unique). Only the axes the variant sets are named; a variant that sets none (the base
    /// of a `OneAtATime` study) is `KKKK-base`.
    pub fn folder(&self, study: &Study<E>) -> String {
        let parts: Vec<String> = study
            .axes
            .iter()
            .zip(&self.choice)
            .filter_map(|(a, k)| k.map(|k| format!("{}={}", a.key(), a.value_short(k))))
            .collect();
        let tail = if parts.is_empty() {
            "base".to_string()
        } else {
            parts.join("_")
        };
        let mut name = format!("{:04}-{tail}", self.index);
        name = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._=+-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        name.truncate(MAX_FOLDER);
        name
    }
}

/// A study file with the file it came from.
#[derive(Debug, Clone)]
pub struct LoadedStudy<E> {
    /// The parsed and validated study.
    pub study: Study<E>,
    /// The study file.
    pub path: PathBuf,
    /// Its text (to locate errors of the variants at their axis entries).
    pub text: String,
    /// The base file, resolved against the study file's folder.
    pub base: PathBuf,
}

impl<E: EffectEntry> LoadedStudy<E> {
    /// An error at a field of the study file, located in its text.
    pub fn error(&self, field: &str, message: impl Into<String>) -> SceneError {
        validate::located(&self.path, &self.text, field, message.into())
    }
}

impl<E: EffectEntry> Study<E> {
    /// Number of variants.
    pub fn len(&self) -> usize {
        match self.combine {
            Combine::Grid => self.axes.iter().map(StudyAxis::len).product(),
            Combine::Zip => self.axes.first().map_or(0, StudyAxis::len),
            Combine::OneAtATime => 1 + self.axes.iter().map(StudyAxis::len).sum::<usize>(),
        }
    }

    /// True when the study has no variant.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The variants, in order: for `Grid` the first axis varies slowest; for `OneAtATime`
    /// the base, then the first axis's values, then the second's, ...
    pub fn variants(&self) -> Vec<Variant<E>> {
        (0..self.len()).map(|k| self.variant(k)).collect()
    }

    /// Variant `index` (< [`Study::len`]).
    pub fn variant(&self, index: usize) -> Variant<E> {
        let choice: Vec<Option<usize>> = match self.combine {
            Combine::Zip => vec![Some(index); self.axes.len()],
            Combine::Grid => {
                let mut rest = index;
                let mut c = vec![Some(0); self.axes.len()];
                for (a, axis) in self.axes.iter().enumerate().rev() {
                    c[a] = Some(rest % axis.len());
                    rest /= axis.len();
                }
                c
            }
            Combine::OneAtATime => {
                let mut c = vec![None; self.axes.len()];
                let mut rest = index;
                for (a, axis) in self.axes.iter().enumerate() {
                    if rest == 0 {
                        break;
                    }
                    if rest <= axis.len() {
                        c[a] = Some(rest - 1);
                        break;
                    }
                    rest -= axis.len();
                }
                c
            }
        };
        let mut sets: Vec<String> = self.sets.clone();
        let mut effects = Vec::new();
        for (axis, k) in self.axes.iter().zip(&choice) {
            let Some(k) = *k else { continue };
            match axis {
                StudyAxis::Set { path, values } => {
                    sets.push(format!("{}={}", path.trim(), values[k].trim()))
                }
                StudyAxis::Effects { block, lists } => {
                    effects.push((block.clone(), lists[k].clone()))
                }
            }
        }
        Variant {
            index,
            overrides: self
                .axes
                .iter()
                .zip(&choice)
                .map(|(a, k)| {
                    (
                        a.key(),
                        k.map_or_else(|| "base".into(), |k| a.value_text(k)),
                    )
                })
                .collect(),
            choice,
            sets,
            effects,
        }
    }

    /// Checks the study itself: a plain name, a base, one or more axes each with values,
    /// one RON value per set value, no axis twice, equal lengths under `Zip`. The variants'
    /// scenes are checked by the caller, which can build them.
    pub fn validate(&self, v: &mut Validator) {
        let n = &self.name;
        v.check("name", validate::plain_name(n), || {
            format!("must be a single folder name (no `/`, `\\`, `.` or `..`), got {n:?}")
        });
        v.check("base", !self.base.trim().is_empty(), || {
            "must name the base scene or compare file".into()
        });
        validate::check_sets(v, "sets", &self.sets);
        v.check("axes", !self.axes.is_empty(), || {
            "a study needs one or more axes".into()
        });
        let one = self.combine == Combine::OneAtATime;
        v.check("accuracy_cost", !self.accuracy_cost || one, || {
            format!(
                "an accuracy–cost study varies one knob at a time against its most accurate \
                 value: it needs combine: OneAtATime, got {:?}",
                self.combine
            )
        });
        for (a, axis) in self.axes.iter().enumerate() {
            let f = format!("axes[{a}]");
            v.check(&f, !axis.is_empty(), || {
                format!("axis `{}` has no values", axis.key())
            });
            let dup = self.axes[..a].iter().any(|o| o.key() == axis.key());
            v.check(&f, !dup, || format!("axis `{}` is given twice", axis.key()));
            if let StudyAxis::Set { path, values } = axis {
                v.check(&format!("{f}.path"), !path.trim().is_empty(), || {
                    "must not be empty".into()
                });
                v.check(&format!("{f}.path"), !path.contains('='), || {
                    format!("is a field path without `=`, got {path:?}")
                });
                for (k, val) in values.iter().enumerate() {
                    let vf = format!("{f}.values[{k}]");
                    v.check(&vf, !val.trim().is_empty(), || "must not be empty".into());
                    if let Err(m) = validate::single_value(val) {
                        v.check(&vf, false, || m);
                    }
                    let again = values[..k].iter().any(|o| o.trim() == val.trim());
                    v.check(&vf, !again, || format!("value {val:?} is listed twice"));
                }
            }
            if let StudyAxis::Effects { lists, .. } = axis {
                for (k, l) in lists.iter().enumerate() {
                    let again = lists[..k].contains(l);
                    v.check(&format!("{f}.lists[{k}]"), !again, || {
                        "this effect list is listed twice".into()
                    });
                }
            }
            if self.combine == Combine::Zip {
                let n0 = self.axes[0].len();
                v.check(&f, axis.len() == n0, || {
                    format!(
                        "combine: Zip runs the k-th value of every axis together: axis `{}` \
                         has {} values, axis `{}` has {n0}",
                        axis.key(),
                        axis.len(),
                        self.axes[0].key()
                    )
                });
            }
        }
    }

    /// The study folder (the `--out` override wins).
    pub fn output_dir(&self, out: Option<&Path>) -> PathBuf {
        match (out, &self.output.dir) {
            (Some(o), _) => o.to_path_buf(),
            (None, Some(d)) => PathBuf::from(d),
            (None, None) => PathBuf::from("runs").join(&self.name),
        }
    }
}

/// Parses and validates study text; `file` names it in errors.
pub fn parse_study<E: EffectEntry>(text: &str, file: &str) -> Result<Study<E>, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let s: Study<E> = validate::deserialize_as(text, file)?;
    let mut v = Validator::default();
    s.validate(&mut v);
    validate::first_error(v, text, file, validate::locate_indexed)?;
    Ok(s)
}

/// Reads and validates a study file and resolves its base against the file's folder.
pub fn load_study<E: EffectEntry>(path: &Path) -> Result<LoadedStudy<E>, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::unlocated(
            file.clone(),
            String::new(),
            format!("cannot read the study file: {e}"),
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text).to_string();
    let study: Study<E> = parse_study(&text, &file)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let base = dir.join(study.base.trim());
    let loaded = LoadedStudy {
        study,
        path: path.to_path_buf(),
        text,
        base,
    };
    if !loaded.base.is_file() {
        return Err(loaded.error(
            "base",
            format!(
                "no such file {} (the base is relative to the study file), got {:?}",
                loaded.base.display(),
                loaded.study.base
            ),
        ));
    }
    Ok(loaded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect::EffectParams;

    /// A one-effect registry for the tests.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    enum Fx {
        Rotation,
    }
    #[derive(Debug)]
    struct Rot;
    impl EffectParams for Rot {
        fn name(&self) -> &'static str {
            "Rotation"
        }
        fn kind(&self) -> crate::effect::EffectKind<'_> {
            crate::effect::EffectKind::Method(self)
        }
    }
    impl EffectEntry for Fx {
        fn params(&self) -> &dyn EffectParams {
            &Rot
        }
    }

    const TEXT: &str = r#"Study(
    name: "t",
    base: "base.ron",
    axes: [
        Set(path: "method.young", values: ["10e9", "15e9", "20e9"]),
        Effects(lists: [[], [Rotation]]),
    ],
)"#;

    #[test]
    fn grid_varies_the_first_axis_slowest_and_names_folders_stably() {
        let s: Study<Fx> = parse_study(TEXT, "t.ron").unwrap();
        let v = s.variants();
        assert_eq!(v.len(), 6);
        assert_eq!(v[3].choice, vec![Some(1), Some(1)]);
        assert_eq!(v[3].sets, vec!["method.young=15e9".to_string()]);
        assert_eq!(v[3].effects, vec![(String::new(), vec![Fx::Rotation])]);
        assert_eq!(v[3].folder(&s), "0003-method.young=15e9_effects=Rotation");
        assert_eq!(v[4].folder(&s), "0004-method.young=20e9_effects=none");
        assert_eq!(v[3].overrides[1], ("effects".into(), "[Rotation]".into()));
    }

    #[test]
    fn one_at_a_time_runs_the_base_then_each_value_alone() {
        let text = TEXT.replace("axes:", "combine: OneAtATime,\n    axes:");
        let s: Study<Fx> = parse_study(&text, "t.ron").unwrap();
        let v = s.variants();
        assert_eq!(v.len(), 1 + 3 + 2);
        assert_eq!(v[0].choice, vec![None, None]);
        assert!(v[0].sets.is_empty() && v[0].effects.is_empty());
        assert_eq!(v[0].folder(&s), "0000-base");
        assert_eq!(v[0].overrides[0], ("method.young".into(), "base".into()));
        assert_eq!(v[3].choice, vec![Some(2), None]);
        assert_eq!(v[3].sets, vec!["method.young=20e9".to_string()]);
        assert!(v[3].effects.is_empty());
        assert_eq!(v[3].folder(&s), "0003-method.young=20e9");
        assert_eq!(v[4].choice, vec![None, Some(0)]);
        assert!(v[4].sets.is_empty());
        assert_eq!(v[4].effects, vec![(String::new(), vec![])]);
        assert_eq!(v[5].folder(&s), "0005-effects=Rotation");
    }

    #[test]
    fn zip_needs_equal_lengths_and_errors_are_located_at_the_axis() {
        let text = TEXT.replace("axes:", "combine: Zip,\n    axes:");
        let e = parse_study::<Fx>(&text, "t.ron").unwrap_err();
        assert_eq!(e.field, "axes[1]");
        assert_eq!((e.line, e.col), (7, 9), "{e}");
        assert!(
            e.message.contains("2 values") && e.message.contains("has 3"),
            "{e}"
        );
        let text = TEXT.replace(r#""15e9""#, r#""15e9, skin: 1""#);
        let e = parse_study::<Fx>(&text, "t.ron").unwrap_err();
        assert_eq!(e.field, "axes[0].values[1]");
        assert_eq!((e.line, e.col), (5, 52), "{e}");
        let text = TEXT.replace("axes:", "accuracy_cost: true,\n    axes:");
        let e = parse_study::<Fx>(&text, "t.ron").unwrap_err();
        assert_eq!(e.field, "accuracy_cost");
        assert!(
            e.message.contains("OneAtATime") && e.message.contains("Grid"),
            "{e}"
        );
        let text = TEXT.replace(r#""20e9""#, r#""10e9""#);
        let e = parse_study::<Fx>(&text, "t.ron").unwrap_err();
        assert!(e.to_string().contains("listed twice"), "{e}");
    }
}
