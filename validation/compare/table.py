#!/usr/bin/env python3
"""Tabulates finished `saxum compare` folders (their compare.json) for docs/comparison.md:
one row per folder and method with E, ν, peak σ1, onset, band mode and angles, cracks, cost."""
import json
import sys
from pathlib import Path

KEYS = [
    ("E (GPa)", "E (GPa)"),
    ("ν", "ν"),
    ("peak σ1 (MPa)", "peak σ1 (MPa)"),
    ("ε1 at the peak (%)", "ε1 peak (%)"),
    ("σci, MPa (% of peak)", "σci MPa (%)"),
    ("σcd, MPa (% of peak)", "σcd MPa (%)"),
    ("cracks: tensile (mode I)", "tensile"),
    ("cracks: shear (mode II)", "shear"),
    ("localization onset (% of peak)", "onset (% peak)"),
    ("strain bands: mode (angles to σ1)", "strain bands"),
    ("damage bands: mode (angles to σ1)", "damage bands"),
    ("wall time (s)", "wall (s)"),
]


def main(dirs):
    head = ["case", "method"] + [k[1] for k in KEYS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for d in dirs:
        j = json.loads((Path(d) / "compare.json").read_text())
        table = {r["quantity"]: r["values"] for r in j["table"]}
        for k, label in enumerate(j["labels"]):
            row = [Path(d).name, label] + [table.get(q, ["—"] * len(j["labels"]))[k] for q, _ in KEYS]
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
