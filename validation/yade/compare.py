#!/usr/bin/python3
"""Saxum vs Yade, side by side, on the same packing (issue 19).

One command runs one compression test in both codes and writes a table:

    /usr/bin/python3 validation/yade/compare.py SCENE.ron OUT_DIR [--packing FILE | --yade-packing N SEED]
        [--set PATH=VALUE ...] [--sigma3 PA] [--post-peak 0.8]

* the packing: the scene's own (exported with `saxum export`), a given `x y z r` file, or a
  Yade radius-growth packing made by make_packing.py;
* Saxum runs the scene on that packing (`specimen=Import(...)`), one thread;
* Yade runs jcfpm_test.py with the same micro-parameters, the same bond set (gamma between
  the k-th and (k+1)-th smallest D/(Ra+Rb), k = Saxum's bond count), the same dt (Saxum's),
  damping, platen speed, frictionless platens and stop rule, one thread (yade -j1);
* both curves are analysed by the same code: UCS (peak axial stress), secant E between 10%
  and 50% of the peak and tangent E (least squares over 10-50%), both on the platen strain,
  Poisson's ratio over the same range (mean lateral strain fitted to the particle
  displacements), cracks at the peak by mode, steps to the peak, wall time and steps/s.

Writes OUT_DIR/{saxum/, yade/, packing.xyzr, result.json, table.md}. Not part of CI.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def saxum_bin():
    b = os.path.join(ROOT, "target", "release", "saxum")
    if not os.path.exists(b):
        subprocess.run(["cargo", "build", "--release", "--bin", "saxum"], cwd=ROOT, check=True)
    return b


def read_csv(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
        rows = [dict(zip(head, (float(x) for x in line.strip().split(",")))) for line in f
                if line.strip()]
    return rows


def read_ron_dem(scene_text):
    """The DEM micro-parameters of a scene file (flat `name: value` fields)."""
    import re
    vals = {}
    for k in ["young", "stiffness_ratio", "tensile_strength", "cohesion", "friction_deg",
              "residual_friction_deg", "density", "lambda"]:
        m = re.search(r"\b%s:\s*(Some\()?([-+0-9.eE]+)" % k, scene_text)
        if m:
            vals[k] = float(m.group(2))
    m = re.search(r"Coordination\(([-+0-9.eE]+)\)", scene_text)
    vals["coordination"] = float(m.group(1)) if m else None
    m = re.search(r"Range\(([-+0-9.eE]+)\)", scene_text)
    vals["range"] = float(m.group(1)) if m else None
    m = re.search(r"Velocity\(([-+0-9.eE]+)\)", scene_text)
    vals["velocity"] = float(m.group(1)) if m else None
    return vals


def gamma_for(packing, nbonds):
    """An interaction range that bonds exactly the nbonds pairs of smallest D/(Ra+Rb)."""
    import numpy as np
    d = np.loadtxt(packing, comments="#", ndmin=2)
    x, r = d[:, :3], d[:, 3]
    try:
        from scipy.spatial import cKDTree
        t = cKDTree(x)
        pairs = t.query_pairs(3.0 * 2 * r.max(), output_type="ndarray")
    except ImportError:
        n = len(r)
        i, j = np.triu_indices(n, 1)
        pairs = np.stack([i, j], 1)
    i, j = pairs[:, 0], pairs[:, 1]
    ratio = np.linalg.norm(x[j] - x[i], axis=1) / (r[i] + r[j])
    ratio.sort()
    return 0.5 * (ratio[nbonds - 1] + ratio[nbonds]), ratio[nbonds - 1], ratio[nbonds]


def analyse(rows, key_eps, key_sig, key_lat, key_tens, key_shear, step0=0):
    peak = max(rows, key=lambda r: r[key_sig])
    ip = rows.index(peak)
    pre = rows[: ip + 1]
    s_pk = peak[key_sig]

    def at(frac):
        tgt = frac * s_pk
        for a, b in zip(pre, pre[1:]):
            if a[key_sig] < tgt <= b[key_sig]:
                w = (tgt - a[key_sig]) / (b[key_sig] - a[key_sig])
                return {k: a[k] + w * (b[k] - a[k]) for k in a}
        return None

    p10, p50 = at(0.1), at(0.5)
    e_sec = (p50[key_sig] - p10[key_sig]) / (p50[key_eps] - p10[key_eps])
    band = [r for r in pre if 0.1 * s_pk <= r[key_sig] <= 0.5 * s_pk]
    n = len(band)
    mx = sum(r[key_eps] for r in band) / n
    my = sum(r[key_sig] for r in band) / n
    sxx = sum((r[key_eps] - mx) ** 2 for r in band)
    sxy = sum((r[key_eps] - mx) * (r[key_sig] - my) for r in band)
    e_tan = sxy / sxx if sxx > 0 else float("nan")
    lat = lambda r: 0.5 * (r[key_lat[0]] + r[key_lat[1]])
    nu = -(lat(p50) - lat(p10)) / (p50[key_eps] - p10[key_eps])
    return dict(ucs=s_pk, e_secant=e_sec, e_tangent=e_tan, nu=nu,
                tensile_at_peak=int(peak[key_tens]), shear_at_peak=int(peak[key_shear]),
                steps_to_peak=int(peak["step"] - step0), strain_at_peak=peak[key_eps])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--packing")
    ap.add_argument("--yade-packing", nargs=2, type=int, metavar=("COUNT", "SEED"))
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--post-peak", type=float, default=0.8,
                    help="stop when the stress falls below this fraction of the peak")
    ap.add_argument("--max-strain", type=float, default=0.03)
    ap.add_argument("--young-factor", type=float, default=1.0,
                    help="multiply Y in both codes (1 + 1e-9 k: a realisation of the same test, "
                         "for the chaotic scatter of the failure; see ensemble.py)")
    ap.add_argument("--analyse-only", action="store_true",
                    help="re-analyse the runs already in OUT_DIR")
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    sx = saxum_bin()
    packing = os.path.join(out, "packing.xyzr")
    if args.analyse_only:
        pass
    elif args.packing:
        import shutil
        shutil.copy(args.packing, packing)
    elif args.yade_packing:
        n, seed = args.yade_packing
        subprocess.run(["yade", "-n", "-j1", "-x", os.path.join(HERE, "make_packing.py"),
                        packing, str(n), str(seed), "1", "2", "1"], check=True,
                       stdout=open(os.path.join(out, "make_packing.log"), "w"),
                       stderr=subprocess.STDOUT)
    else:
        subprocess.run([sx, "export", args.scene, packing] + sum(
            (["--set", s] for s in args.set), []), check=True)
    text = open(args.scene).read()
    par = read_ron_dem(text)
    par["young"] *= args.young_factor
    sets = list(args.set) + ["method.young=%r" % par["young"]] * (args.young_factor != 1.0) + [
        'specimen=Import(path: "%s")' % packing,
        "stop.post_peak_fraction=%r" % args.post_peak,
        "stop.max_strain=%r" % args.max_strain,
        "output.plots=false", "output.snapshot_every=0",
    ]
    sdir = os.path.join(out, "saxum")
    t0 = time.time()
    if not args.analyse_only:
        subprocess.run([sx, "run", args.scene, "--out", sdir, "--threads", "1", "--overwrite"] +
                       sum((["--set", s] for s in sets), []), check=True,
                       stdout=open(os.path.join(out, "saxum.log"), "w"),
                       stderr=subprocess.STDOUT)
    sx_total = time.time() - t0
    ssum = json.load(open(os.path.join(sdir, "summary.json")))
    srows = read_csv(os.path.join(sdir, "curve.csv"))
    srows = [r for r in srows if r.get("phase", 1) == 1]
    ax = int(srows[0]["axis1"])
    an = "xyz"[ax]
    for r in srows:
        r["platen_len"] = r["wall_%s_hi" % an] - r["wall_%s_lo" % an]
    L0 = srows[0]["platen_len"]
    for r in srows:
        r["eps_platen"] = (L0 - r["platen_len"]) / L0
    gamma, g_lo, g_hi = gamma_for(packing, ssum["bonds_initial"])
    sigma3 = 0.0
    if "Triaxial" in text or any("Triaxial" in s for s in args.set):
        import re
        m = re.search(r"confining:\s*([-+0-9.eE]+)", " ".join(args.set) + " " + text)
        sigma3 = float(m.group(1)) if m else 0.0
    ycfg = dict(packing=packing, out=os.path.join(out, "yade"),
                young=par["young"], stiffness_ratio=par["stiffness_ratio"],
                tensile_strength=par["tensile_strength"], cohesion=par["cohesion"],
                friction_deg=par["friction_deg"],
                residual_friction_deg=par.get("residual_friction_deg", par["friction_deg"]),
                density=par["density"], gamma=gamma, dt=ssum["dt"],
                damping=par.get("lambda", 0.0), velocity=par["velocity"], axis=an,
                sigma3=sigma3, post_peak_fraction=args.post_peak, max_strain=args.max_strain,
                record_every=100)
    cfgp = os.path.join(out, "yade.json")
    json.dump(ycfg, open(cfgp, "w"), indent=1)
    t0 = time.time()
    if not args.analyse_only:
        subprocess.run(["yade", "-n", "-j1", "-x", os.path.join(HERE, "jcfpm_test.py"), cfgp],
                       check=True, stdout=open(os.path.join(out, "yade.log"), "w"),
                       stderr=subprocess.STDOUT, cwd=out)
    yd_total = time.time() - t0
    ysum = json.load(open(os.path.join(out, "yade", "summary.json")))
    yrows = read_csv(os.path.join(out, "yade", "curve.csv"))
    a_s = analyse(srows, "eps_platen", "sig1", ("eps2", "eps3"), "cracks_tensile",
                  "cracks_shear", step0=srows[0]["step"])
    a_y = analyse(yrows, "eps_axial", "sigma_axial", ("eps_lat1", "eps_lat2"), "tensile",
                  "shear", step0=yrows[0]["step"] - 100)
    perf_s = ssum["performance"]
    a_s.update(steps=ssum["steps"], wall_s=perf_s["loop_s"],
               steps_per_s=ssum["steps"] / perf_s["loop_s"],
               particle_steps_per_s=perf_s["particle_steps_per_s"], bonds=ssum["bonds_initial"],
               total_s=sx_total)
    a_y.update(steps=ysum["steps"], wall_s=ysum["wall_s"], steps_per_s=ysum["steps_per_s"],
               particle_steps_per_s=ysum["particle_steps_per_s"], bonds=ysum["bonds"],
               total_s=yd_total)
    res = dict(scene=args.scene, packing=packing, spheres=ssum["particles"], gamma=gamma,
               young_factor=args.young_factor,
               gamma_bracket=[g_lo, g_hi], dt=ssum["dt"], sigma3=sigma3, saxum=a_s, yade=a_y)
    json.dump(res, open(os.path.join(out, "result.json"), "w"), indent=1)
    rel = lambda k: 100.0 * (a_s[k] - a_y[k]) / a_y[k] if a_y[k] else float("nan")
    lines = ["| quantity | Saxum | Yade | difference |", "|---|---|---|---|"]
    fmt = [("ucs", "UCS (MPa)", 1e-6, "%.2f"), ("e_secant", "secant E 10-50% (GPa)", 1e-9, "%.3f"),
           ("e_tangent", "tangent E 10-50% (GPa)", 1e-9, "%.3f"), ("nu", "ν", 1, "%.4f"),
           ("tensile_at_peak", "tensile cracks at peak", 1, "%d"),
           ("shear_at_peak", "shear cracks at peak", 1, "%d"),
           ("steps_to_peak", "steps to peak", 1, "%d"), ("bonds", "bonds", 1, "%d"),
           ("steps", "steps run", 1, "%d"), ("wall_s", "loop wall time (s, 1 core)", 1, "%.1f"),
           ("steps_per_s", "steps/s", 1, "%.1f"),
           ("particle_steps_per_s", "particle-steps/s", 1, "%.3g")]
    for k, name, sc, f in fmt:
        d = ("%+.1f%%" % rel(k)) if k != "nu" else ("%+.4f" % (a_s[k] - a_y[k]))
        lines.append("| %s | %s | %s | %s |" % (name, f % (a_s[k] * sc), f % (a_y[k] * sc), d))
    table = "\n".join(lines)
    open(os.path.join(out, "table.md"), "w").write(
        "%s on %s (%d spheres, gamma %.5f, dt %.4e s, sigma3 %.3g Pa)\n\n%s\n" % (
            os.path.basename(args.scene), os.path.basename(packing), ssum["particles"], gamma,
            ssum["dt"], sigma3, table))
    print(table)


if __name__ == "__main__":
    main()
