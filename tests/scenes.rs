//! Scene files: every shipped scene parses; every bad scene under `tests/scenes/bad/` fails
//! with a message that names the file, the line and the field (the expected fragments are in
//! the file's first line, `// expect: a|b|c`); every bad packing under
//! `tests/scenes/bad/packings/` is refused by the reader with its `# expect: a|b` fragments;
//! every scene under `tests/scenes/warn/` loads with a located plausibility warning
//! (`// warn: a|b`).

use saxum::scene;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ron_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

#[test]
fn bad_scenes_fail_with_located_messages() {
    let files = ron_files("tests/scenes/bad");
    assert!(
        files.len() >= 40,
        "expected the bad-scene set, found {}",
        files.len()
    );
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .unwrap_or_else(|| panic!("{} lacks an expect line", f.display()));
        let err = match scene::load(&f) {
            Ok(_) => panic!("{} parsed but should fail", f.display()),
            Err(e) => e.to_string(),
        };
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(err.contains(&name), "{name}: message lacks the file: {err}");
        for frag in expect.split('|').filter(|s| !s.is_empty()) {
            assert!(err.contains(frag), "{name}: message lacks `{frag}`: {err}");
        }
    }
}

/// The expected fragments of a corpus file: its first line after `prefix`.
fn expected(f: &std::path::Path, prefix: &str) -> Vec<String> {
    let text = std::fs::read_to_string(f).unwrap();
    let line = text.lines().next().unwrap_or("");
    line.strip_prefix(prefix)
        .unwrap_or_else(|| panic!("{} lacks a `{prefix}` line", f.display()))
        .split('|')
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

#[test]
fn bad_packings_are_refused_with_file_line_and_value() {
    let dir = root().join("tests/scenes/bad/packings");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 12, "found {}", files.len());
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let err = match saxum::core::specimen::read_xyzr(&f) {
            Ok(s) => panic!("{name}: read {} spheres but should fail", s.len()),
            Err(e) => e.to_string(),
        };
        for frag in expected(&f, "# expect: ") {
            assert!(err.contains(&frag), "{name}: message lacks `{frag}`: {err}");
        }
    }
}

#[test]
fn implausible_scenes_load_with_located_warnings() {
    let files = ron_files("tests/scenes/warn");
    assert!(files.len() >= 7, "found {}", files.len());
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let l = scene::load(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
        let frags = expected(&f, "// warn: ");
        let hit = l
            .warnings
            .iter()
            .map(|w| w.to_string())
            .find(|w| w.contains(&name) && frags.iter().all(|frag| w.contains(frag.as_str())));
        assert!(
            hit.is_some(),
            "{name}: no warning with {frags:?} in {:?}",
            l.warnings
        );
    }
    // Shipped scenes draw none.
    for f in ron_files("configs") {
        let l = scene::load(&f).unwrap();
        assert!(l.warnings.is_empty(), "{}: {:?}", f.display(), l.warnings);
    }
}

#[test]
fn good_and_shipped_scenes_parse() {
    let mut files = ron_files("tests/scenes/good");
    files.extend(ron_files("configs"));
    assert!(!files.is_empty());
    for f in files {
        if let Err(e) = scene::load(&f) {
            panic!("{e}");
        }
    }
}

#[test]
fn set_overrides_reach_through_enum_variants() {
    let f = root().join("tests/scenes/good/small-dem.ron");
    let l = scene::load_with(
        &f,
        &[
            "method.young=17e9".into(),
            "specimen.count=800".into(),
            "effects.1.lambda=0.3".into(),
            "seed=11".into(),
        ],
    )
    .unwrap();
    let scene::Method::Dem(d) = &l.scene.method else {
        panic!()
    };
    assert_eq!(d.young, 17e9);
    assert_eq!(l.scene.seed, 11);
    assert!(matches!(
        l.scene.effects[1],
        scene::EffectConfig::LocalDamping(l) if l.lambda == 0.3
    ));
    let e = scene::load_with(&f, &["method.young=-1".into()]).unwrap_err();
    assert!(e.to_string().contains("method.Dem.young"), "{e}");
    // One value per --set: a second field cannot ride along in the value.
    let e = scene::load_with(&f, &["method.young=16e9, timestep_safety: 1.0".into()]).unwrap_err();
    assert!(
        e.to_string().contains("method.young") && e.to_string().contains("more than one RON value"),
        "{e}"
    );
    // An unknown field is inserted into the written struct and rejected there, with the
    // expected names listed.
    let e = scene::load_with(&f, &["method.nosuch=1".into()]).unwrap_err();
    assert!(
        e.to_string().contains("`nosuch`") && e.to_string().contains("young"),
        "{e}"
    );
    // One under a value that is not a struct goes through the resolved scene.
    let e = scene::load_with(&f, &["seed.nosuch=1".into()]).unwrap_err();
    assert!(e.to_string().contains("no such field"), "{e}");
}

#[test]
fn resolved_scene_round_trips() {
    let f = root().join("tests/scenes/good/small-dem.ron");
    let l = scene::load(&f).unwrap();
    let text = l.scene.to_ron();
    let back = scene::parse(&text, "resolved").unwrap();
    assert_eq!(back, l.scene);
}

#[test]
#[ignore]
fn print_bad_scene_messages() {
    for f in ron_files("tests/scenes/bad") {
        println!("{}", scene::load(&f).unwrap_err());
    }
}

#[test]
fn set_overrides_accept_enum_values_and_report_bad_ones() {
    let f = root().join("tests/scenes/good/small-dem.ron");
    let l = scene::load_with(
        &f,
        &[
            "loading.rate=StrainRate(0.5)".into(),
            "method.interaction=Range(1.3)".into(),
            "specimen.shape=Box(size: (0.1, 0.1, 0.1))".into(),
        ],
    )
    .unwrap();
    assert!(matches!(
        l.scene.loading,
        scene::LoadingConfig::Uniaxial { rate: scene::Rate::StrainRate(r), .. } if r == 0.5
    ));
    let scene::Method::Dem(d) = &l.scene.method else {
        panic!()
    };
    assert_eq!(d.interaction, saxum::dem::config::Interaction::Range(1.3));
    // A bad enum value is a located error naming the variant.
    let e = scene::load_with(&f, &["loading.rate=Speed(3.0)".into()]).unwrap_err();
    assert!(e.to_string().contains("Speed") && e.line > 0, "{e}");
}

/// Overrides whose value spans comments (the true-triaxial scene's loading has comment lines
/// with brackets), and overrides of fields the file leaves at their defaults with enum values
/// (inserted into the written parent struct, with missing intermediate structs).
#[test]
fn set_overrides_replace_commented_values_and_insert_defaulted_fields() {
    let f = root().join("configs/cube-true-triaxial-gpd.ron");
    let l = scene::load_with(
        &f,
        &["loading=Uniaxial(axis: Y, rate: StrainRate(2.0), platen_friction: 0.5)".into()],
    )
    .unwrap();
    assert!(matches!(
        l.scene.loading,
        scene::LoadingConfig::Uniaxial { platen_friction, rate: scene::Rate::StrainRate(r), .. }
            if platen_friction == 0.5 && r == 2.0
    ));
    let l = scene::load_with(
        &f,
        &[
            "method.damage.softening=Linear(strain_ratio: 3.0)".into(),
            "method.damage.crack_damage=0.9".into(),
            "loading.servo.max_stage_steps=9000".into(),
            "loading.platen_friction=0.25".into(),
            "output.cracks=false".into(),
        ],
    )
    .unwrap();
    let scene::Method::Gpd(g) = &l.scene.method else {
        panic!()
    };
    assert_eq!(
        g.damage.softening,
        saxum::gpd::config::Softening::Linear {
            fracture_energy: None,
            compressive_fracture_energy: None,
            band_width: None,
            strain_ratio: Some(3.0),
        }
    );
    assert_eq!(g.damage.crack_damage, 0.9);
    // The written residual is kept.
    assert_eq!(g.damage.residual, 0.1);
    let scene::LoadingConfig::TrueTriaxial {
        servo,
        platen_friction,
        sigma2,
        ..
    } = &l.scene.loading
    else {
        panic!()
    };
    assert_eq!(servo.max_stage_steps, 9000);
    assert_eq!(servo.ramp_time, 0.0005);
    assert_eq!(*platen_friction, 0.25);
    assert_eq!(*sigma2, 20e6);
    assert!(!l.scene.output.cracks);
    // A missing intermediate struct is written too (the small DEM scene has no `servo`).
    let d = root().join("tests/scenes/good/small-dem.ron");
    let e = scene::load_with(
        &d,
        &["method.damage.softening=Linear(strain_ratio: 3.0)".into()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("damage"), "{e}");
    // An inserted bad value is still a located error.
    let e = scene::load_with(
        &f,
        &["method.damage.softening=Linear(strain_ratio: 0.5)".into()],
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("softening.Linear.strain_ratio") && e.line > 0,
        "{e}"
    );
    // An unknown field inside an enum variant is rejected, not silently dropped.
    let e = scene::load_with(&d, &["loading.bogus=1".into()]).unwrap_err();
    assert!(
        e.to_string().contains("`bogus`") && e.to_string().contains("platen_friction"),
        "{e}"
    );
    // The residual must be reached before the tensile branch is fully damaged (η = 5).
    let e = scene::load_with(
        &f,
        &["method.damage.softening=Linear(strain_ratio: 10.0)".into()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("ultimate_tensile_ratio (5)"), "{e}");
    scene::load_with(
        &f,
        &[
            "method.damage.softening=Linear(strain_ratio: 10.0)".into(),
            "method.damage.ultimate_tensile_ratio=20".into(),
        ],
    )
    .unwrap();
}
