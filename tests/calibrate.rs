//! `saxum calibrate` end to end: a reduced calibration (two parameters, a 300-sphere DEM
//! sample) meets its targets, writes its tables and calibrated scene, and run again reruns
//! nothing; bad calibration files are refused at their field before anything runs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn saxum() -> Command {
    Command::new(env!("CARGO_BIN_EXE_saxum"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-calibrate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs `saxum calibrate FILE --out OUT`: its output and text.
fn calibrate(file: &Path, out: &Path) -> (Output, String) {
    let o = saxum()
        .arg("calibrate")
        .arg(file)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let t = text(&o);
    (o, t)
}

/// `calibration.csv` of a calibration folder: its text, header and rows.
fn table(out: &Path) -> (String, String, Vec<String>) {
    let csv = std::fs::read_to_string(out.join("calibration.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines.map(str::to_string).collect();
    (csv, header, rows)
}

/// The best (last accepted) row of a calibration table.
fn best<'a>(header: &str, rows: &'a [String]) -> &'a str {
    rows.iter()
        .rev()
        .find(|r| col(header, r, "accepted") == "1")
        .unwrap()
}

/// The value of column `name` in a CSV row.
fn col<'a>(header: &str, row: &'a str, name: &str) -> &'a str {
    let k = header
        .split(',')
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header}"));
    row.split(',').nth(k).unwrap()
}

#[test]
fn a_reduced_calibration_meets_its_targets_and_resumes_without_rerunning() {
    let out = tmp("tiny");
    let file = root().join("tests/calibrate/tiny.ron");
    let (o, t) = calibrate(&file, &out);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("every target met"), "{t}");
    let (csv, header, rows) = table(&out);
    let header = header.as_str();
    // The start misses E by far (Y ×2.7), so at least one step was needed.
    let e0: f64 = col(header, &rows[0], "ucs_E_error").parse().unwrap();
    assert!(e0 > 0.5, "{csv}");
    assert!(rows.len() >= 2 && rows.len() <= 6, "{csv}");
    // The best (last accepted) row meets both targets, and the calibrated scene holds its
    // parameters.
    let best = best(header, &rows);
    for q in ["ucs_E_error", "ucs_strength_error"] {
        let e: f64 = col(header, best, q).parse().unwrap();
        assert!(e.abs() <= 0.05, "{q} = {e}: {csv}");
    }
    let young: f64 = col(header, best, "young").parse().unwrap();
    let scene = std::fs::read_to_string(out.join("calibrated/ucs.ron")).unwrap();
    let cal = saxum()
        .args(["check"])
        .arg(out.join("calibrated/ucs.ron"))
        .output()
        .unwrap();
    assert!(cal.status.success(), "{}", text(&cal));
    assert!(
        scene.contains(&format!("young: {young:?}")) || scene.contains(&format!("young: {young}")),
        "young {young} not in {scene}"
    );
    assert!(std::fs::read_to_string(out.join("calibration.md"))
        .unwrap()
        .contains("every target met"));
    // The confirmation ran the best point on 500 spheres: both targets tabulated, with the
    // small sample's values of the best row and the confirmation's own.
    let conf = std::fs::read_to_string(out.join("confirm.csv")).unwrap();
    let lines: Vec<&str> = conf.lines().collect();
    assert_eq!(lines.len(), 3, "{conf}");
    let e_small: f64 = col(lines[0], lines[1], "calibrated_error").parse().unwrap();
    let e_best: f64 = col(header, best, "ucs_E_error").parse().unwrap();
    assert!((e_small - e_best).abs() < 1e-9, "{conf}");
    let e_big: f64 = col(lines[0], lines[1], "confirmed").parse().unwrap();
    assert!(e_big > 1e9 && e_big < 1e11, "{conf}");
    let scene500 = std::fs::read_dir(out.join("confirm/evals"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path()
        .join("ucs.ron");
    assert!(std::fs::read_to_string(&scene500)
        .unwrap()
        .contains("count: 500"));
    // The evaluations' runs write no VTU snapshots or figures (only what the targets need).
    let mut stack = vec![out.join("evals")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("");
                assert!(
                    !matches!(ext, "vtu" | "pvd" | "png" | "svg"),
                    "{}",
                    p.display()
                );
            }
        }
    }
    // Run again: every evaluation is found finished; the table is the same.
    let (o, t) = calibrate(&file, &out);
    assert!(o.status.success(), "{t}");
    assert!(t.contains(", 0 run now)"), "{t}");
    assert!(!t.contains("started"), "{t}");
    assert_eq!(
        std::fs::read_to_string(out.join("calibration.csv")).unwrap(),
        csv
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_calibration_files_are_refused_at_their_field_before_anything_runs() {
    let good = std::fs::read_to_string(root().join("tests/calibrate/tiny.ron")).unwrap();
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = root().join("tests/scenes/good/small-dem.ron");
    let good = good.replace("../scenes/good/small-dem.ron", &scene.display().to_string());
    // (replacement, field in the message, bad value in the message, line)
    let cases = [
        (
            (
                "test: \"ucs\", quantity: Young",
                "test: \"uniaxial\", quantity: Young",
            ),
            "targets[0].test",
            "\"uniaxial\"",
            13,
        ),
        (
            ("path: \"method.cohesion\"", "path: \"method.cohesionn\""),
            "parameters[1].path",
            "cohesionn",
            18,
        ),
        (
            ("start: 50e6, min: 5e6", "start: 50e6, min: 80e6"),
            "parameters[1].start",
            "got 50000000",
            18,
        ),
        (("budget: 8", "budget: 0"), "budget", "got 0", 20),
        (
            ("small-dem.ron", "no-such-scene.ron"),
            "tests[0].scene",
            "no-such-scene.ron",
            8,
        ),
    ];
    for ((from, to), field, bad, line) in cases {
        let f = dir.join("c.ron");
        assert!(good.contains(from), "{from}");
        std::fs::write(&f, good.replace(from, to)).unwrap();
        let out = dir.join("out");
        let (o, t) = calibrate(&f, &out);
        assert!(!o.status.success(), "{to}: {t}");
        assert!(
            t.contains(&format!("{}:{line}:", f.display())),
            "{to}: line {line}: {t}"
        );
        assert!(t.contains(&format!("field `{field}`")), "{to}: {t}");
        assert!(t.contains(bad), "{to}: {t}");
        assert!(!out.exists(), "{to}: something ran");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An envelope calibration (two criterion parameters of a tiny homogeneous GPD specimen, three
/// true-triaxial failure points of a known criterion, two of them fitted) meets its RMS, finds
/// the criterion's σc, and confirms the best point at the third point; a fit index beyond the
/// points is refused at its field.
#[test]
fn an_envelope_calibration_recovers_the_criterion_and_confirms_every_point() {
    let out = tmp("envelope");
    let file = root().join("tests/calibrate/envelope-tiny.ron");
    let (o, t) = calibrate(&file, &out);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("every target met"), "{t}");
    // The start is 31–36% low; the criterion's σc (200 MPa) is found within 5%.
    let (csv, header, rows) = table(&out);
    let header = header.as_str();
    let e0: f64 = col(header, &rows[0], "p0_sigma1_error").parse().unwrap();
    assert!(e0 < -0.2, "{csv}");
    let best = best(header, &rows);
    let sc: f64 = col(header, best, "sigma_c").parse().unwrap();
    assert!((sc / 200e6 - 1.0).abs() < 0.05, "σc {sc}: {csv}");
    // Every point, the unfitted p1 included, is in the envelope table with its simulated σ1.
    let env = std::fs::read_to_string(out.join("envelope.csv")).unwrap();
    let rows: Vec<&str> = env.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{env}");
    let h = env.lines().next().unwrap();
    assert_eq!(col(h, rows[1], "fitted"), "0");
    for r in &rows {
        let e: f64 = col(h, r, "error").parse().unwrap();
        assert!(e.abs() < 0.06, "{env}");
    }
    assert!(std::fs::read_to_string(out.join("envelope.md"))
        .unwrap()
        .contains("**met**"));
    assert!(out.join("figures/envelope.png").is_file());
    let c = saxum()
        .arg("check")
        .arg(out.join("calibrated/envelope.ron"))
        .output()
        .unwrap();
    assert!(c.status.success(), "{}", text(&c));
    // A fit index beyond the three points is refused at its field, before anything runs.
    let dir = tmp("envelope-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = std::fs::read_to_string(&file)
        .unwrap()
        .replace("fit: [0, 2]", "fit: [0, 5]");
    let scene = root().join("tests/calibrate/tiny-true-triaxial-gpd.ron");
    let bad = bad.replace(
        "\"tiny-true-triaxial-gpd.ron\"",
        &format!("{:?}", scene.display().to_string()),
    );
    let f = dir.join("c.ron");
    std::fs::write(&f, bad).unwrap();
    let (o, t) = calibrate(&f, &dir.join("out"));
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("field `envelope.fit[1]`"), "{t}");
    assert!(t.contains("got 5"), "{t}");
    assert!(!dir.join("out").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&out);
}
