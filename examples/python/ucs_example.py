#!/usr/bin/env python3
"""A small uniaxial compression test (UCS) of bonded-DEM andesite, run from Python.

Runs the scene embedded below (500 bonded spheres in a 0.1 × 0.2 × 0.1 m prism, loaded along y,
the seed-001 andesite micro-parameters with weakened bonds) to its post-peak stop, or any scene
file given with --scene, then prints the elastic constants and strength and plots

* the stress–strain curve (σ1 and volumetric strain against ε1) -> ucs_curve.png,
* a damage map of the mid-plane normal to z of the last frame (the particles at their
  reference positions) -> ucs_damage_midplane.png.

    pip install ./crates/python matplotlib
    python examples/python/ucs_example.py --out runs/py-ucs
    python examples/python/ucs_example.py --scene configs/andesite-ucs-dem-smoke.ron --threads 2

Without matplotlib the run and the printed results still work; the figures are skipped.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import saxum

SCENE = """
Scene(
    name: "py-ucs",
    seed: 7,
    specimen: Packing(shape: Box(size: (0.1, 0.2, 0.1)), count: 500, radius_ratio: 2.0),
    material: (density: 3000.0),
    method: Dem((
        young: 16e9,
        stiffness_ratio: 0.5,
        tensile_strength: 10e6,
        cohesion: 100e6,
        friction_deg: 1.0,
        interaction: Coordination(10.0),
    )),
    loading: Uniaxial(axis: Y, rate: Velocity(0.025)),
    effects: [Rotation, LocalDamping(lambda: 0.4)],
    stop: (max_strain: 0.02, post_peak_fraction: 0.2, max_steps: 200000),
    output: (curve_every: 50, snapshot_every: 1000, plots: false),
)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, help="a scene file (default: the scene embedded here)")
    ap.add_argument("--out", type=Path, default=Path("runs/py-ucs"), help="run folder")
    ap.add_argument("--threads", type=int, default=None, help="rayon threads (results do not depend on it)")
    ap.add_argument(
        "--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
        help="override a scene value, as for `saxum run --set` (repeatable)",
    )
    args = ap.parse_args()

    if args.scene is None:
        scene = saxum.Scene.from_str(SCENE, name="ucs_example.py", sets=args.sets)
    else:
        scene = saxum.Scene.load(args.scene, sets=args.sets)
    # Frames are needed for the damage map: ask for one every 1000 steps if the scene has none.
    if scene["output.snapshot_every"] is None:
        scene.set("output.snapshot_every", 1000)

    print(f"running {scene.name} ({scene['specimen.count']} particles) into {args.out} ...")
    run = saxum.run(scene, out=args.out, threads=args.threads, overwrite=True)
    s, a = run.summary, run.analysis["curve"]
    print(f"stop: {s['stop']} after {s['steps']} steps, {s['performance']['wall_s']:.1f} s")
    print(f"E = {a['young_modulus'] / 1e9:.2f} GPa, nu = {a['poisson_ratio']:.3f}")
    print(f"UCS = {a['peak']['stress'] / 1e6:.2f} MPa at eps1 = {a['peak']['eps1']:.4e}")
    print(f"cracks: {s['cracks']['tensile']} tensile, {s['cracks']['shear']} shear")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figures (pip install matplotlib)")
        return 0

    curve = run.curve
    eps1 = np.asarray(curve["eps1"])
    sig1 = np.asarray(curve["sig1"]) / 1e6
    eps_v = np.asarray(curve["eps_v"])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(eps1 * 100, sig1, color="k", label="σ1")
    ax.set_xlabel("axial strain ε1 (%)")
    ax.set_ylabel("axial stress σ1 (MPa)")
    ax2 = ax.twinx()
    ax2.plot(eps1 * 100, eps_v * 100, color="tab:blue", ls="--", label="εv")
    ax2.set_ylabel("volumetric strain εv (%), compaction positive", color="tab:blue")
    ax.set_title(f"{scene.name}: UCS {a['peak']['stress'] / 1e6:.1f} MPa")
    fig.tight_layout()
    curve_png = args.out / "ucs_curve.png"
    fig.savefig(curve_png, dpi=150)

    frame = run.frames()[-1]
    # Particles within one largest radius of the mid-plane normal to z, drawn where they were
    # in the reference configuration (fragments thrown off after failure stay in place).
    mid = frame.midplane(axis=2)
    x0 = frame.reference_positions
    fig, ax = plt.subplots(figsize=(4, 6))
    sc = ax.scatter(
        x0[mid, 0], x0[mid, 1], c=frame.damage[mid],
        s=(frame.radii[mid] / frame.radii.max() * 9) ** 2, cmap="inferno_r", vmin=0, vmax=1,
    )
    fig.colorbar(sc, ax=ax, label="damage (broken bond fraction)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m), loading axis")
    ax.set_title(f"damage on the mid-plane normal to z\n(reference positions), step {frame.step}")
    fig.tight_layout()
    map_png = args.out / "ucs_damage_midplane.png"
    fig.savefig(map_png, dpi=150)
    print(f"wrote {curve_png} and {map_png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
