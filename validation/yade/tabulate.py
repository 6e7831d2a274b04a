#!/usr/bin/python3
"""Collects the result.json of compare.py runs into one markdown table (one row per run).

    /usr/bin/python3 validation/yade/tabulate.py RUN_DIR [RUN_DIR ...]
"""
import json
import os
import sys

args = sys.argv[1:]
stats = "--stats" in args
args = [a for a in args if a != "--stats"]
rows = []
for d in args:
    p = os.path.join(d, "result.json")
    if not os.path.exists(p):
        print("skipped (no result.json):", d, file=sys.stderr)
        continue
    rows.append((os.path.basename(os.path.normpath(d)), json.load(open(p))))

pct = lambda a, b: 100.0 * (a - b) / b if b else float("nan")
print("| run | spheres | σ3 (MPa) | UCS Saxum / Yade (MPa) | Δ | secant E (GPa) | Δ | "
      "tangent E (GPa) | Δ | ν | tensile cracks at peak | Δ | steps to peak | "
      "particle-steps/s Saxum / Yade | speed ratio |")
print("|---" * 15 + "|")
ucs = []
for name, r in rows:
    s, y = r["saxum"], r["yade"]
    ucs.append(pct(s["ucs"], y["ucs"]))
    print("| %s | %d | %.1f | %.2f / %.2f | %+.1f%% | %.2f / %.2f | %+.1f%% | %.2f / %.2f | "
          "%+.1f%% | %.3f / %.3f | %d / %d | %+.1f%% | %d / %d | %.3g / %.3g | %.1f× |" % (
              name, r["spheres"], r["sigma3"] * 1e-6, s["ucs"] * 1e-6, y["ucs"] * 1e-6,
              pct(s["ucs"], y["ucs"]), s["e_secant"] * 1e-9, y["e_secant"] * 1e-9,
              pct(s["e_secant"], y["e_secant"]), s["e_tangent"] * 1e-9,
              y["e_tangent"] * 1e-9, pct(s["e_tangent"], y["e_tangent"]), s["nu"], y["nu"],
              s["tensile_at_peak"], y["tensile_at_peak"],
              pct(s["tensile_at_peak"], y["tensile_at_peak"]), s["steps_to_peak"],
              y["steps_to_peak"], s["particle_steps_per_s"], y["particle_steps_per_s"],
              s["particle_steps_per_s"] / y["particle_steps_per_s"]))
if ucs:
    print("\nmean UCS difference %+.2f%% over %d runs" % (sum(ucs) / len(ucs), len(ucs)))

if stats and len(rows) > 1:
    import statistics as st
    print("\n| quantity | Saxum mean ± sd | Yade mean ± sd | difference of the means |")
    print("|---|---|---|---|")
    for k, name, sc in [("ucs", "UCS (MPa)", 1e-6), ("e_secant", "secant E (GPa)", 1e-9),
                        ("e_tangent", "tangent E (GPa)", 1e-9), ("nu", "ν", 1.0),
                        ("tensile_at_peak", "tensile cracks at peak", 1.0),
                        ("steps_to_peak", "steps to peak", 1.0)]:
        a = [r["saxum"][k] * sc for _, r in rows]
        b = [r["yade"][k] * sc for _, r in rows]
        ma, mb = st.mean(a), st.mean(b)
        print("| %s | %.4g ± %.2g | %.4g ± %.2g | %+.1f%% |" % (
            name, ma, st.stdev(a), mb, st.stdev(b), 100.0 * (ma - mb) / mb))
    print("\n%d realisations (Y·(1 + 1e-9 k))" % len(rows))
