//! Tests of the specimen module: packings (density, overlap, containment,
//! determinism), lattices, `x y z r` I/O and config validation.

use super::*;
use std::path::{Path, PathBuf};

use std::time::Instant;

fn packing(shape: Shape, count: usize, ratio: f64, seed: u64) -> Specimen {
    let cfg = SpecimenConfig::Packing {
        shape,
        count,
        radius_ratio: ratio,
        compaction: Default::default(),
    };
    generate(&cfg, seed, Path::new(".")).expect("packing")
}

fn report(name: &str, s: &Specimen, t: f64) {
    eprintln!(
        "{name}: n={} time={t:.2}s porosity={:.4} overlap/Rmin={:.5} protrusion/Rmin={:.2e} Z(1.0)={:.3} Z(1.01)={:.3} rmin={:.4e} rmax={:.4e}",
        s.len(),
        s.porosity(),
        s.max_overlap() / s.rmin(),
        s.max_protrusion() / s.rmin(),
        s.mean_coordination(1.0),
        s.mean_coordination(1.01),
        s.rmin(),
        s.rmax()
    );
}

fn check_packing(s: &Specimen, count: usize, ratio: f64, max_porosity: f64) {
    assert_eq!(s.len(), count);
    let (rmin, rmax) = (s.rmin(), s.rmax());
    assert!(rmax / rmin >= 1.0 && rmax / rmin <= ratio * (1.0 + 1e-12));
    assert!(s.porosity() <= max_porosity, "porosity {}", s.porosity());
    assert!(
        s.max_overlap() <= 0.01 * rmin,
        "overlap {}",
        s.max_overlap() / rmin
    );
    assert!(
        s.max_protrusion() <= 1e-3 * rmin,
        "protrusion {}",
        s.max_protrusion() / rmin
    );
}

#[test]
fn box_packing_dense_and_inside() {
    let t = Instant::now();
    let s = packing(
        Shape::Box {
            size: [1.0, 2.0, 1.0],
        },
        2000,
        2.0,
        7,
    );
    report("box 2000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 2000, 2.0, 0.40);
}

#[test]
fn cylinder_packing_dense_and_inside() {
    let t = Instant::now();
    let shape = Shape::Cylinder {
        radius: 0.5,
        height: 2.0,
        axis: 1,
    };
    let s = packing(shape, 2000, 2.0, 3);
    report("cylinder 2000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 2000, 2.0, 0.42);
}

#[test]
#[ignore]
fn packing_10k_timing() {
    let t = Instant::now();
    let s = packing(
        Shape::Box {
            size: [1.0, 2.0, 1.0],
        },
        10_000,
        2.0,
        1,
    );
    report("box 10000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 10_000, 2.0, 0.40);
}

#[test]
#[ignore]
fn packing_100k_timing() {
    let t = Instant::now();
    let s = packing(
        Shape::Box {
            size: [1.0, 2.0, 1.0],
        },
        100_000,
        2.0,
        1,
    );
    report("box 100000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 100_000, 2.0, 0.38);
}

#[test]
fn packing_independent_of_thread_count() {
    let shape = Shape::Cylinder {
        radius: 0.5,
        height: 1.0,
        axis: 2,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| packing(shape, 1500, 2.0, 5))
    };
    let a = run(1);
    assert_eq!(a, run(3));
}

#[test]
fn same_seed_same_packing_different_seed_differs() {
    let shape = Shape::Box {
        size: [1.0, 1.0, 1.0],
    };
    let a = packing(shape, 300, 2.0, 11);
    let b = packing(shape, 300, 2.0, 11);
    let c = packing(shape, 300, 2.0, 12);
    assert_eq!(a, b);
    assert_ne!(a.centers, c.centers);
}

fn lattice_spec(shape: Shape, kind: LatticeKind, spacing: f64) -> Specimen {
    let cfg = SpecimenConfig::Lattice {
        shape,
        kind,
        spacing,
    };
    generate(&cfg, 0, Path::new(".")).expect("lattice")
}

fn nn_distance(s: &Specimen) -> f64 {
    let mut best = f64::INFINITY;
    grid::for_each_pair_within(
        &s.centers,
        2.0 * s.rmax() * 1.5,
        |_, _| 1.5 * 2.0 * s.rmax(),
        |_, _, d| best = best.min(d),
    );
    best
}

#[test]
fn simple_cubic_lattice() {
    let s = lattice_spec(
        Shape::Box {
            size: [1.0, 2.0, 0.5],
        },
        LatticeKind::SimpleCubic,
        0.1,
    );
    assert_eq!(s.len(), 10 * 20 * 5);
    assert_eq!(s.lattice_spacing, Some(0.1));
    assert!((nn_distance(&s) - 0.1).abs() < 1e-12);
    assert!((s.radii[0] - 0.05).abs() < 1e-15);
    assert!((s.centers[0] - Vec3::new(0.05, 0.05, 0.05)).norm() < 1e-12);
    assert!(s.max_protrusion() <= 1e-9);
    // Interior particles have 6 neighbours at dx.
    assert!(s.mean_coordination(1.001) > 4.5);
    let cyl = Shape::Cylinder {
        radius: 0.5,
        height: 1.0,
        axis: 2,
    };
    let c = lattice_spec(cyl, LatticeKind::SimpleCubic, 0.1);
    assert!(c.max_protrusion() <= 1e-9);
    assert!(c.len() > 500 && c.len() < 785, "{}", c.len());
}

#[test]
fn hcp_lattice() {
    let dx = 0.1;
    let s = lattice_spec(
        Shape::Box {
            size: [1.0, 1.0, 1.0],
        },
        LatticeKind::Hcp,
        dx,
    );
    assert!((nn_distance(&s) - dx).abs() < 1e-12);
    assert!(s.max_protrusion() <= 1e-9);
    // Density close to sqrt(2)/dx^3 (minus boundary losses).
    assert!(s.len() > 1000 && s.len() < 1415, "{}", s.len());
    // Interior coordination is 12.
    let mut nb = vec![0usize; s.len()];
    grid::for_each_pair_within(
        &s.centers,
        1.01 * dx,
        |_, _| 1.01 * dx,
        |i, j, _| {
            nb[i] += 1;
            nb[j] += 1;
        },
    );
    let mut interior = 0;
    for (c, &n) in s.centers.iter().zip(&nb) {
        if c.iter().all(|&x| x > 2.0 * dx && x < 1.0 - 2.0 * dx) {
            assert_eq!(n, 12, "at {c:?}");
            interior += 1;
        }
    }
    assert!(interior > 100);
    let cyl = Shape::Cylinder {
        radius: 0.3,
        height: 0.6,
        axis: 0,
    };
    let c = lattice_spec(cyl, LatticeKind::Hcp, dx);
    assert!(c.max_protrusion() <= 1e-9 && !c.is_empty());
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saxum-specimen-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn xyzr_round_trip() {
    let dir = temp_dir("rt");
    let src = dir.join("in.txt");
    std::fs::write(
        &src,
        "# exported by yade\n#format x_y_z_r\n\n0 0 0 0.5\n 1.5,2.25 ,-3e-2, 1e-3 # trailing\n\t1.1\t0.2\t0.3\t0.4\n",
    )
    .unwrap();
    let s = read_xyzr(&src).unwrap();
    assert_eq!(s.len(), 3);
    assert_eq!(s.centers[1], Vec3::new(1.5, 2.25, -3e-2));
    assert_eq!(s.radii[1], 1e-3);
    assert_eq!(s.shape, None);
    assert_eq!(s.bbox_min, Vec3::new(-0.5, -0.5, -0.5));
    let out = dir.join("out.xyzr");
    write_xyzr(&out, &s).unwrap();
    let back = read_xyzr(&out).unwrap();
    assert_eq!(back, s);
    // Through generate, with a path relative to the scene folder.
    let g = generate(
        &SpecimenConfig::Import {
            path: "out.xyzr".into(),
        },
        0,
        &dir,
    )
    .unwrap();
    assert_eq!(g, s);
    // A packing round-trips bit for bit too.
    let p = packing(
        Shape::Box {
            size: [1.0, 1.0, 1.0],
        },
        50,
        2.0,
        1,
    );
    write_xyzr(&out, &p).unwrap();
    let q = read_xyzr(&out).unwrap();
    assert_eq!(q.centers, p.centers);
    assert_eq!(q.radii, p.radii);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn xyzr_errors_name_file_and_line() {
    let dir = temp_dir("err");
    let cases = [
        (
            "three.txt",
            "# c\n0 0 0 1\n\n1 2 3\n",
            4,
            "expected 4 numbers",
        ),
        ("word.txt", "0 0 0 1\n0 0 abc 1\n", 2, "expected 4 numbers"),
        ("five.txt", "0 0 0 1 2\n", 1, "expected 4 numbers"),
        (
            "neg.txt",
            "0 0 0 1\n#x\n0 0 0 -1\n",
            3,
            "radius must be > 0",
        ),
        ("zero.txt", "0 0 0 0\n", 1, "radius must be > 0"),
        ("nan.txt", "0 0 0 1\n0 NaN 0 1\n", 2, "non-finite"),
        ("inf.txt", "inf 0 0 1\n", 1, "non-finite"),
    ];
    for (name, text, line, what) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let msg = read_xyzr(&p).unwrap_err().to_string();
        assert!(msg.contains(&format!("{name}:{line}:")), "{msg}");
        assert!(msg.contains(what), "{msg}");
    }
    let p = dir.join("empty.txt");
    std::fs::write(&p, "# nothing\n\n").unwrap();
    let msg = read_xyzr(&p).unwrap_err().to_string();
    assert!(
        msg.contains("empty.txt") && msg.contains("no particles"),
        "{msg}"
    );
    let msg = read_xyzr(&dir.join("missing.txt")).unwrap_err().to_string();
    assert!(
        msg.contains("missing.txt") && msg.contains("cannot read"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Packings that cannot be simulated are refused with the file, the line(s) and the values:
/// one sphere, a repeated line, concentric spheres, a stray sphere at 1e30 m, a heavy
/// overlap; a small overlap (as compaction leaves) is accepted.
#[test]
fn xyzr_refuses_unsimulable_packings() {
    let dir = temp_dir("unsim");
    let base = "0 0 0 0.5\n1 0 0 0.5\n0 1 0 0.5\n1 1 0 0.5\n";
    let cases = [
        (
            "one.txt",
            "# c\n\n0 0 0 1\n".to_string(),
            "one.txt:3: the file holds one sphere",
        ),
        (
            "repeated.txt",
            format!("{base}0 1 0 0.5\n"),
            "repeated.txt:3 and line 5: the spheres have the same centre (0, 1, 0)",
        ),
        (
            "concentric.txt",
            format!("{base}#\n1 0 0 0.25\n"),
            "concentric.txt:2 and line 6: the spheres have the same centre",
        ),
        (
            "stray.txt",
            format!("{base}1e30 0 0 0.5\n"),
            "stray.txt:5: the sphere at (1000000000000000000000000000000, 0, 0) lies",
        ),
        (
            "overlap.txt",
            format!("{base}0.4 0 0 0.5\n"),
            "overlap.txt:1 and line 5: the spheres overlap by 6.0000e-1 m, more than 0.5",
        ),
    ];
    for (name, text, what) in cases {
        let p = dir.join(name);
        std::fs::write(&p, &text).unwrap();
        let msg = read_xyzr(&p).unwrap_err().to_string();
        assert!(msg.contains(what), "{name}: {msg}");
    }
    // A slight overlap (2% of a radius) and a thin slab pass.
    let p = dir.join("ok.txt");
    std::fs::write(&p, format!("{base}0.5 0.5 0.7 0.01\n2 0 0 0.51\n")).unwrap();
    assert_eq!(read_xyzr(&p).unwrap().len(), 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 100,000-sphere packing file (a jittered cubic arrangement with touching spheres) reads
/// and passes every check; the time is printed (the pair checks use the k-d tree).
#[test]
fn xyzr_checks_a_large_file() {
    let dir = temp_dir("large");
    let n = 46; // 46³ = 97,336 spheres
    let mut text = String::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let jit = |m: u64| {
                    0.01 * (crate::rng::unit(5, m, (i * n * n + j * n + k) as u64, 0) - 0.5)
                };
                text += &format!(
                    "{} {} {} 0.5\n",
                    i as f64 + jit(0),
                    j as f64 + jit(1),
                    k as f64 + jit(2)
                );
            }
        }
    }
    let p = dir.join("large.xyzr");
    std::fs::write(&p, &text).unwrap();
    let t = Instant::now();
    let s = read_xyzr(&p).unwrap();
    eprintln!(
        "read and checked {} spheres in {:.3} s",
        s.len(),
        t.elapsed().as_secs_f64()
    );
    assert_eq!(s.len(), n * n * n);
    // The same file with one repeated line deep inside is refused, naming both lines.
    let dup = text.lines().nth(50_000).unwrap().to_string();
    std::fs::write(&p, format!("{text}{dup}\n")).unwrap();
    let msg = read_xyzr(&p).unwrap_err().to_string();
    assert!(
        msg.contains(&format!("large.xyzr:50001 and line {}", n * n * n + 1)),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_configs_name_the_field() {
    let good = Shape::Box {
        size: [1.0, 1.0, 1.0],
    };
    let pk = |shape, count, radius_ratio| SpecimenConfig::Packing {
        shape,
        count,
        radius_ratio,
        compaction: Compaction::Auto,
    };
    let lt = |shape, spacing| SpecimenConfig::Lattice {
        shape,
        kind: LatticeKind::Hcp,
        spacing,
    };
    let cases = vec![
        (pk(good, 1, 2.0), "specimen.count must be >= 2, got 1"),
        (
            pk(good, 10, 0.5),
            "specimen.radius_ratio must be >= 1, got 0.5",
        ),
        (
            pk(good, 10, f64::NAN),
            "specimen.radius_ratio must be >= 1, got NaN",
        ),
        (pk(good, 10, 1e9), "specimen.radius_ratio must be <= 20"),
        (pk(good, usize::MAX, 2.0), "specimen.count must be <="),
        (
            pk(
                Shape::Box {
                    size: [1.0, -2.0, 1.0],
                },
                10,
                2.0,
            ),
            "specimen.shape.size[1] must be finite and > 0, got -2",
        ),
        (
            pk(
                Shape::Box {
                    size: [1.0, f64::INFINITY, 1.0],
                },
                10,
                2.0,
            ),
            "specimen.shape.size[1]",
        ),
        (
            pk(
                Shape::Cylinder {
                    radius: 0.0,
                    height: 1.0,
                    axis: 2,
                },
                10,
                2.0,
            ),
            "specimen.shape.radius must be finite and > 0, got 0",
        ),
        (
            pk(
                Shape::Cylinder {
                    radius: 1.0,
                    height: f64::NAN,
                    axis: 2,
                },
                10,
                2.0,
            ),
            "specimen.shape.height",
        ),
        (
            pk(
                Shape::Cylinder {
                    radius: 1.0,
                    height: 1.0,
                    axis: 3,
                },
                10,
                2.0,
            ),
            "specimen.shape.axis must be 0 (x), 1 (y) or 2 (z), got 3",
        ),
        (
            lt(good, 0.0),
            "specimen.spacing must be finite and > 0, got 0",
        ),
        (lt(good, 1.5), "specimen.spacing must not exceed"),
        (lt(good, 1e-6), "specimen.spacing is too small"),
        (
            SpecimenConfig::Import { path: " ".into() },
            "specimen.path must not be empty",
        ),
    ];
    for (cfg, want) in cases {
        let msg = generate(&cfg, 0, Path::new(".")).unwrap_err().to_string();
        assert!(msg.contains(want), "{msg} (wanted {want})");
    }
    // Missing import file: an error, not a panic.
    let cfg = SpecimenConfig::Import {
        path: "no/such/file.xyzr".into(),
    };
    assert!(generate(&cfg, 0, Path::new("/nonexistent")).is_err());
}

#[test]
fn config_parses_from_ron() {
    let cfg: SpecimenConfig = ron::from_str(
        "Packing(shape: Cylinder(radius: 0.025, height: 0.1, axis: 2), count: 5000, radius_ratio: 2.0)",
    )
    .unwrap();
    assert_eq!(
        cfg,
        SpecimenConfig::Packing {
            shape: Shape::Cylinder {
                radius: 0.025,
                height: 0.1,
                axis: 2
            },
            count: 5000,
            radius_ratio: 2.0,
            compaction: Compaction::Auto,
        }
    );
    let l: SpecimenConfig =
        ron::from_str("Lattice(shape: Box(size: (1.0, 1.0, 1.0)), kind: Hcp, spacing: 0.1)")
            .unwrap();
    assert!(matches!(
        l,
        SpecimenConfig::Lattice {
            kind: LatticeKind::Hcp,
            ..
        }
    ));
    assert!(ron::from_str::<SpecimenConfig>("Import(path: \"a.txt\", extra: 1)").is_err());
}

#[test]
fn tiny_and_degenerate_packings_do_not_panic() {
    let s = packing(
        Shape::Box {
            size: [1.0, 1.0, 1.0],
        },
        2,
        1.0,
        0,
    );
    assert_eq!(s.len(), 2);
    assert!(s.max_overlap() <= 0.01 * s.rmin());
    assert!(s.max_protrusion() <= 1e-3 * s.rmin());
    let flat = packing(
        Shape::Box {
            size: [1.0, 1.0, 0.01],
        },
        40,
        3.0,
        0,
    );
    assert!(flat.max_overlap() <= 0.01 * flat.rmin());
    assert!(flat.max_protrusion() <= 1e-3 * flat.rmin());
}

/// The packer's output for one input per protocol, as a checksum of the bit patterns of its
/// centres and radii, recorded per [`PACKING_VERSION`]: a change of the packer that moves any
/// sphere fails here until the version is raised (and the checksums recorded), so that
/// packing caches keyed on the version never hand out packings of an earlier packer.
#[test]
fn packing_output_is_that_of_its_version() {
    let recorded: &[(u32, Compaction, u64)] = &[
        (1, Compaction::Growth, 0xe469_8afe_3f69_539f),
        (1, Compaction::Pressure, 0x07e1_5459_49f9_2fb4),
    ];
    for protocol in [Compaction::Growth, Compaction::Pressure] {
        let cfg = SpecimenConfig::Packing {
            shape: Shape::Box {
                size: [1.0, 1.0, 1.0],
            },
            count: 300,
            radius_ratio: 2.0,
            compaction: protocol,
        };
        let s = generate(&cfg, 11, Path::new(".")).unwrap();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for (c, r) in s.centers.iter().zip(&s.radii) {
            for x in [c.x, c.y, c.z, *r] {
                for b in x.to_bits().to_le_bytes() {
                    h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
                }
            }
        }
        let expected = recorded
            .iter()
            .find(|(v, p, _)| *v == PACKING_VERSION && *p == protocol)
            .map(|&(_, _, c)| c);
        assert_eq!(
            Some(h),
            expected,
            "the {protocol:?} packer's output changed: raise PACKING_VERSION and record \
             ({}, Compaction::{protocol:?}, {h:#018x})",
            PACKING_VERSION + 1
        );
    }
}

fn pressure(shape: Shape, count: usize, ratio: f64, seed: u64) -> Specimen {
    let cfg = SpecimenConfig::Packing {
        shape,
        count,
        radius_ratio: ratio,
        compaction: Compaction::Pressure,
    };
    generate(&cfg, seed, Path::new(".")).expect("packing")
}

/// The `Pressure` protocol in a box and a cylinder: as dense as `Growth` (the same box and
/// seed: `Pressure` 0.3925, `Growth` 0.3946), inside, overlaps below 1% of Rmin, independent
/// of the thread count.
#[test]
fn pressure_packing_dense_inside_and_thread_independent() {
    let t = Instant::now();
    let b = Shape::Box {
        size: [1.0, 2.0, 1.0],
    };
    let s = pressure(b, 2000, 2.0, 7);
    report("pressure box 2000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 2000, 2.0, 0.40);
    let c = Shape::Cylinder {
        radius: 0.5,
        height: 2.0,
        axis: 1,
    };
    let t = Instant::now();
    let s = pressure(c, 2000, 2.0, 3);
    report("pressure cylinder 2000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 2000, 2.0, 0.42);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| pressure(b, 600, 1.5, 5))
    };
    assert_eq!(run(1), run(3));
}

#[test]
#[ignore]
fn packing_10k_pressure_timing() {
    let t = Instant::now();
    let s = pressure(
        Shape::Box {
            size: [1.0, 2.0, 1.0],
        },
        10_000,
        2.0,
        1,
    );
    report("pressure box 10000", &s, t.elapsed().as_secs_f64());
    check_packing(&s, 10_000, 2.0, 0.38);
}
