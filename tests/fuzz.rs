//! Property tests (proptest) of the three readers of user input: the scene parser
//! (`saxum::scene::parse` and the specimen checks that `check` runs on a parsed scene), `--set`
//! overrides (`saxum::scene::load_with`) and the `x y z r` packing reader. The property: no
//! input panics, and every error is located (a scene error names a line or a field; a packing
//! error names the file).
//!
//! The default suite runs `SAXUM_FUZZ_CASES` cases per property (300 when unset, a few
//! seconds in release); a long run sets it higher:
//! `SAXUM_FUZZ_CASES=100000 cargo test --release --test fuzz`. The coverage-guided
//! (cargo-fuzz) targets of the same readers and properties are in `fuzz/`.

use proptest::prelude::*;
use proptest::test_runner::Config;
use saxum::scene;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn config() -> Config {
    let cases = std::env::var("SAXUM_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

/// The scenes the mutations start from: a DEM packing and a GPD lattice.
fn seeds() -> Vec<String> {
    [
        "tests/scenes/good/small-dem.ron",
        "configs/hydrostatic-gpd.ron",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(root().join(f)).unwrap())
    .collect()
}

/// Fragments that stress the RON lexer, the number parser and the validators.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ":",
    ",",
    "\"",
    "//",
    "/*",
    "*/",
    "\n",
    " ",
    "\u{feff}",
    "é",
    "0",
    "-1",
    "500.5",
    "1e308",
    "1e-320",
    "-0.0",
    "NaN",
    "inf",
    "-inf",
    "1e999",
    "0x10",
    "18446744073709551616",
    "Some(",
    "None",
    "true",
    "Box",
    "Cylinder",
    "Lattice",
    "Import",
    "Packing",
    "count",
    "young",
    "seed",
    "path",
    "axis",
    "Velocity(",
    "Coordination(",
    "Range(",
    "Gravity(g: (0.0, -1e12, 0.0))",
    "Y",
    "r#",
    "'",
    "\\",
];

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(TOKENS).prop_map(str::to_string),
        any::<f64>().prop_map(|x| format!("{x}")),
        any::<i64>().prop_map(|x| format!("{x}")),
        "[ -~]{0,6}".prop_map(|s| s),
    ]
}

/// One edit of a text: delete a range, insert a token, or replace a range by a token
/// (positions as fractions of the length, snapped to character boundaries).
#[derive(Debug, Clone)]
enum Edit {
    Delete(f64, usize),
    Insert(f64, String),
    Replace(f64, usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0..1.0f64, 1usize..40).prop_map(|(a, n)| Edit::Delete(a, n)),
        (0.0..1.0f64, token()).prop_map(|(a, t)| Edit::Insert(a, t)),
        (0.0..1.0f64, 1usize..12, token()).prop_map(|(a, n, t)| Edit::Replace(a, n, t)),
    ]
}

fn boundary(s: &str, frac: f64) -> usize {
    let mut at = ((s.len() as f64) * frac) as usize;
    while at > 0 && !s.is_char_boundary(at) {
        at -= 1;
    }
    at.min(s.len())
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut s = text.to_string();
    for e in edits {
        match e {
            Edit::Delete(a, n) => {
                let i = boundary(&s, *a);
                let j = boundary(&s, ((i + n) as f64 / s.len().max(1) as f64).min(1.0));
                s.replace_range(i..j.max(i), "");
            }
            Edit::Insert(a, t) => {
                let i = boundary(&s, *a);
                s.insert_str(i, t);
            }
            Edit::Replace(a, n, t) => {
                let i = boundary(&s, *a);
                let j = boundary(&s, ((i + n) as f64 / s.len().max(1) as f64).min(1.0));
                s.replace_range(i..j.max(i), t);
            }
        }
    }
    s
}

/// Parses `text`; on success runs the checks `check` runs on the specimen (imports resolve
/// against a folder without files). Lattices too fine to count quickly are skipped: their
/// limit (MAX_PARTICLES) is a validation error, and counting up to it is seconds, not a
/// fuzz case.
fn parse_and_check(text: &str) -> Result<(), scene::SceneError> {
    let s = scene::parse(text, "fuzz.ron")?;
    if let saxum::core::specimen::SpecimenConfig::Lattice { shape, spacing, .. } = &s.specimen {
        if shape.volume() / spacing.powi(3) > 2e5 {
            return Ok(());
        }
    }
    saxum_core::scene::check_geometry(&s, Path::new("/nonexistent-fuzz"), text, "fuzz.ron")
        .map(|_| ())
}

fn located(e: &scene::SceneError) -> bool {
    e.file.starts_with("fuzz.ron") && (e.line > 0 || !e.field.is_empty())
}

proptest! {
    #![proptest_config(config())]

    /// Mutated scenes: no panic, every error located.
    #[test]
    fn mutated_scenes_never_panic_and_errors_are_located(
        which in 0usize..2,
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let text = apply(&seeds()[which], &edits);
        if let Err(e) = parse_and_check(&text) {
            prop_assert!(located(&e), "unlocated error {e:?} for\n{text}");
        }
    }

    /// Arbitrary text: no panic, every error located.
    #[test]
    fn arbitrary_text_never_panics(
        parts in prop::collection::vec(token(), 0..40),
    ) {
        let text = parts.concat();
        if let Err(e) = parse_and_check(&text) {
            prop_assert!(located(&e), "unlocated error {e:?} for\n{text}");
        }
    }

    /// `--set path=value` with known and made-up paths and hostile values: no panic, every
    /// error names the field or a line.
    #[test]
    fn set_overrides_never_panic_and_errors_are_located(
        path in prop_oneof![
            prop::sample::select(&[
                "seed", "name", "specimen", "specimen.count", "specimen.shape",
                "specimen.radius_ratio", "material.density", "method", "method.young",
                "method.interaction", "method.timestep_safety", "loading", "loading.rate",
                "loading.axis", "effects", "effects.0", "effects.1.lambda", "effects.9.x",
                "stop.max_steps", "stop.max_strain", "output.dir", "output.curve_every",
                "", ".", "..", "a..b", "method.Dem.young", "specimen.Packing.count",
            ][..]).prop_map(str::to_string),
            "[a-z_.0-9]{0,12}".prop_map(|s| s),
        ],
        value in prop::collection::vec(token(), 0..4).prop_map(|v| v.concat()),
        raw in any::<bool>(),
    ) {
        let dir = std::env::temp_dir().join(format!("saxum-fuzz-set-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("scene.ron");
        if !f.exists() {
            std::fs::copy(root().join("tests/scenes/good/small-dem.ron"), &f).unwrap();
        }
        // `raw`: the whole argument without `=`.
        let set = if raw { format!("{path}{value}") } else { format!("{path}={value}") };
        if let Err(e) = scene::load_with(&f, std::slice::from_ref(&set)) {
            prop_assert!(
                e.file.contains("scene.ron") && (e.line > 0 || !e.field.is_empty()),
                "unlocated error {e:?} for --set {set}"
            );
        }
    }

    /// Packing files of random rows (numbers, hostile tokens, comments, separators): no
    /// panic; every error names the file.
    #[test]
    fn packing_reader_never_panics_and_names_the_file(
        rows in prop::collection::vec(
            prop_oneof![
                (-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64, 0.0..0.6f64)
                    .prop_map(|(x, y, z, r)| format!("{x} {y} {z} {r}")),
                prop::collection::vec(token(), 0..6).prop_map(|v| v.join(" ")),
                prop::collection::vec(any::<f64>(), 0..6).prop_map(|v| {
                    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",")
                }),
                Just("# comment".to_string()),
                Just(String::new()),
            ],
            0..30,
        ),
        dup in any::<bool>(),
    ) {
        let dir = std::env::temp_dir().join(format!("saxum-fuzz-xyzr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("packing.xyzr");
        let mut text = rows.join("\n");
        if dup {
            if let Some(first) = rows.first() {
                text = format!("{text}\n{first}");
            }
        }
        std::fs::write(&f, &text).unwrap();
        match saxum::core::specimen::read_xyzr(&f) {
            Ok(s) => prop_assert!(s.len() >= 2),
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains("packing.xyzr"), "{m}");
            }
        }
    }
}
