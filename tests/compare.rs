//! `saxum compare` end to end: one lattice cube under DEM and GPD (reduced), the folder it
//! writes, the same particles in both runs, and the refusals.

use std::path::{Path, PathBuf};
use std::process::Command;

fn saxum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_saxum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn compare_runs_both_methods_on_one_specimen_and_writes_the_report() {
    let out = tmp("small");
    let file = root().join("tests/compare/small-lattice.ron");
    let o = saxum()
        .args(["compare"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--set", "stop.max_steps=2500"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    // The one specimen, written once and read back bit for bit.
    let sp = saxum::compare::read_specimen(&out.join("specimen.xyzr")).unwrap();
    assert_eq!(sp.len(), 512);
    assert_eq!(sp.lattice_spacing, Some(0.005));
    // Both runs carry the same particles: the first snapshot's positions agree exactly.
    let first = |label: &str| {
        let d = saxum::analysis::vtu::read_vtu(
            &out.join(label).join("vtu").join("particles_000000001.vtu"),
        )
        .unwrap();
        let ids = d.ids();
        let mut order: Vec<usize> = (0..d.n_points).collect();
        order.sort_by_key(|&i| ids[i]);
        order.iter().map(|&i| d.points[i]).collect::<Vec<_>>()
    };
    let (a, b) = (first("dem"), first("gpd"));
    assert_eq!(a.len(), 512);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    // One step of motion apart at most (the frames are written after step 1).
    assert!(worst < 1e-7, "positions differ by {worst} m");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "| quantity | dem | gpd | gpd vs dem |",
        "| E (GPa) |",
        "| ν |",
        "| peak σ1 (MPa) |",
        "| σci, MPa (% of peak) |",
        "| localization onset (% of peak) |",
        "| wall time (s) |",
        "| particle-steps/s |",
        "| peak memory (MB) |",
        "## Where the methods agree and differ",
    ] {
        assert!(md.contains(needle), "report.md lacks `{needle}`:\n{md}");
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let e = j["table"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["quantity"] == "E (GPa)")
        .unwrap();
    for v in e["numbers"].as_array().unwrap() {
        let v = v.as_f64().expect("both moduli measured");
        assert!(v > 1e9 && v < 5e10, "E = {v}");
    }
    for name in [
        "compare_stress_strain",
        "compare_localization",
        "compare_maps",
        "compare_overview",
    ] {
        for ext in ["png", "svg"] {
            let f = out.join("figures").join(format!("{name}.{ext}"));
            assert!(
                std::fs::metadata(&f)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                f.display()
            );
        }
    }
    // A second compare into the same folder is refused without --overwrite.
    let again = saxum()
        .args(["compare"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(err.contains("--overwrite"), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn compare_refuses_scenes_with_different_loadings() {
    let d = tmp("differ");
    std::fs::create_dir_all(&d).unwrap();
    let text = std::fs::read_to_string(root().join("configs/cube-true-triaxial-dem.ron")).unwrap();
    let a = d.join("a.ron");
    let b = d.join("b.ron");
    std::fs::write(&a, &text).unwrap();
    std::fs::write(&b, text.replace("sigma2: 20e6", "sigma2: 40e6")).unwrap();
    let o = saxum().arg("compare").arg(&a).arg(&b).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("differ in `loading`"), "{err}");
    assert!(err.contains("sigma2:40000000.0"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn compare_file_errors_are_located() {
    let d = tmp("bad");
    std::fs::create_dir_all(&d).unwrap();
    let text = std::fs::read_to_string(root().join("tests/compare/small-lattice.ron")).unwrap();
    // A bad value inside the second method block.
    let bad = d.join("bad.ron");
    std::fs::write(&bad, text.replace("young: 12.5e9", "young: -1.0")).unwrap();
    let o = saxum().arg("compare").arg(&bad).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("methods[1].method"), "{err}");
    assert!(err.contains("young"), "{err}");
    // One block only.
    let i = text.find("        (\n            label: \"gpd\"").unwrap();
    let j = text.rfind("    ],").unwrap();
    let one = d.join("one.ron");
    std::fs::write(&one, format!("{}{}", &text[..i], &text[j..])).unwrap();
    let o = saxum().arg("compare").arg(&one).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("two or more method blocks"), "{err}");
    // An override of one block's field by its label.
    let o = saxum()
        .arg("compare")
        .arg(root().join("tests/compare/small-lattice.ron"))
        .args(["--set", "gpd.method.poisson=0.7", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("poisson"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}
