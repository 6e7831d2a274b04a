//! `--set` overrides: the input's lines are `--set` arguments applied, as `saxum run --set`
//! applies them (`saxum::scene::load_with`), to a shipped scene; the input's first byte picks
//! the scene (a DEM packing or a GPD lattice). The property: no panic, and every error names
//! the scene file and a line or a field.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The shipped scenes, copied once per process into a temporary folder.
const SCENES: [&str; 2] = ["tests/scenes/good/small-dem.ron", "configs/hydrostatic-gpd.ron"];

fn scenes() -> &'static [PathBuf] {
    static FILES: OnceLock<Vec<PathBuf>> = OnceLock::new();
    FILES.get_or_init(|| {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let dir = std::env::temp_dir().join(format!("saxum-fuzz-set-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary folder");
        SCENES
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let to = dir.join(format!("scene{k}.ron"));
                std::fs::copy(root.join(f), &to).expect("shipped scene");
                to
            })
            .collect()
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let sets: Vec<String> = text.lines().map(str::to_string).collect();
    let file = &scenes()[pick as usize % SCENES.len()];
    if let Err(e) = saxum::scene::load_with(file, &sets) {
        assert!(
            e.file.contains("scene") && (e.line > 0 || !e.field.is_empty()),
            "unlocated error {e:?} for --set {sets:?}"
        );
    }
});
