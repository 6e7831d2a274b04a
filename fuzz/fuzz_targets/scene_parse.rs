//! Scene parser: any bytes that are UTF-8 go through `saxum::scene::parse` and, when they
//! parse, through the specimen checks `saxum check` runs (`check_geometry`, imports resolved
//! against a folder without files). The property: no panic, and every error names the file
//! and a line or a field.
#![no_main]

use libfuzzer_sys::fuzz_target;
use saxum::core::specimen::SpecimenConfig;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let result = saxum::scene::parse(text, "fuzz.ron").and_then(|s| {
        // A lattice too fine to count quickly is a validation error at MAX_PARTICLES;
        // counting up to that limit takes seconds, not a fuzz case.
        if let SpecimenConfig::Lattice { shape, spacing, .. } = &s.specimen {
            if shape.volume() / spacing.powi(3) > 2e5 {
                return Ok(());
            }
        }
        saxum_core::scene::check_geometry(&s, Path::new("/nonexistent-fuzz"), text, "fuzz.ron")
            .map(|_| ())
    });
    if let Err(e) = result {
        assert!(
            e.file.starts_with("fuzz.ron") && (e.line > 0 || !e.field.is_empty()),
            "unlocated error {e:?}"
        );
    }
});
