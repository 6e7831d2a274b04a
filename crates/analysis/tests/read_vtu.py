#!/usr/bin/env python3
"""Reads Saxum VTU/PVD output with meshio and checks counts (used by CI).

Usage: read_vtu.py FILE.vtu [FILE.pvd ...] [--points N] [--cells N]
Each .vtu must load with meshio; with --points/--cells its counts must match. Each .pvd must
list at least one data set, and every listed .vtu must load too.
"""
import os
import sys
import xml.etree.ElementTree as ET

import meshio


def check_vtu(path, points=None, cells=None):
    m = meshio.read(path)
    n_cells = sum(len(c.data) for c in m.cells)
    assert len(m.points) > 0 or points == 0, f"{path}: no points"
    if points is not None:
        assert len(m.points) == points, f"{path}: {len(m.points)} points, expected {points}"
    if cells is not None:
        assert n_cells == cells, f"{path}: {n_cells} cells, expected {cells}"
    for name, arr in m.point_data.items():
        assert len(arr) == len(m.points), f"{path}: point array {name} has {len(arr)} rows"
    print(f"ok {path}: {len(m.points)} points, {n_cells} cells, "
          f"point data {sorted(m.point_data)}, cell data {sorted(m.cell_data)}")


def check_pvd(path):
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection", f"{path}: not a PVD collection"
    sets = root.findall("./Collection/DataSet")
    assert sets, f"{path}: empty collection"
    for ds in sets:
        check_vtu(os.path.join(os.path.dirname(path), ds.get("file")))
    print(f"ok {path}: {len(sets)} data sets")


def main(argv):
    points = cells = None
    files = []
    it = iter(argv)
    for a in it:
        if a == "--points":
            points = int(next(it))
        elif a == "--cells":
            cells = int(next(it))
        else:
            files.append(a)
    if not files:
        sys.exit(__doc__)
    for f in files:
        if f.endswith(".pvd"):
            check_pvd(f)
        else:
            check_vtu(f, points, cells)


if __name__ == "__main__":
    main(sys.argv[1:])
