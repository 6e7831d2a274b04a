//! Writes a particle and a bond series and, when Python with meshio is available, reads them
//! with `tests/read_vtu.py` (CI has meshio; locally the meshio part is skipped with a note).

use saxum_analysis::vtu::{read_pvd, read_vtu, BondFrame, ParticleFrame, SnapshotWriter};
use saxum_core::solver::Link;
use saxum_core::{Mat3, Vec3};
use std::process::Command;

#[test]
fn series_reads_back_and_with_meshio() {
    let dir = std::env::temp_dir().join(format!("saxum-meshio-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let n = 40;
    let mut w = SnapshotWriter::new(&dir);
    for step in [0u64, 10_000, 20_000] {
        let pos: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(i as f64 * 0.1, step as f64 * 1e-6, 0.0))
            .collect();
        let f = ParticleFrame {
            step,
            time: step as f64 * 1e-6,
            id: (0..n as u32).collect(),
            pos: pos.clone(),
            radius: vec![0.05; n],
            displacement: vec![Vec3::new(0.0, step as f64 * 1e-6, 0.0); n],
            velocity: vec![Vec3::zeros(); n],
            stress: vec![Mat3::identity() * 1e6; n],
            damage: vec![0.0; n],
            ..Default::default()
        };
        let links: Vec<Link> = (0..n as u32 - 1)
            .map(|i| Link {
                a: i,
                b: i + 1,
                broken: i % 7 == 0,
            })
            .collect();
        let b = BondFrame::from_links(step, f.time, &pos, &f.id, &links, &[]);
        w.write(&f, Some(&b)).unwrap();
    }
    let vtu = dir.join("vtu");
    assert_eq!(read_pvd(&vtu.join("particles.pvd")).unwrap().len(), 3);
    assert_eq!(read_pvd(&vtu.join("bonds.pvd")).unwrap().len(), 3);
    let d = read_vtu(&vtu.join("particles_000010000.vtu")).unwrap();
    assert_eq!((d.n_points, d.n_cells), (n, n));
    let b = read_vtu(&vtu.join("bonds_000020000.vtu")).unwrap();
    assert_eq!((b.n_points, b.n_cells), (n, n - 1));

    let has_meshio = Command::new("python3")
        .args(["-c", "import meshio"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !has_meshio {
        eprintln!("meshio not installed: skipping the meshio check (CI runs it)");
    } else {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_vtu.py");
        let out = Command::new("python3")
            .arg(script)
            .arg(vtu.join("particles_000010000.vtu"))
            .args(["--points", &n.to_string(), "--cells", &n.to_string()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        for pvd in ["particles.pvd", "bonds.pvd"] {
            let out = Command::new("python3")
                .arg(script)
                .arg(vtu.join(pvd))
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
