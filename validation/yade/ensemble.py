#!/usr/bin/python3
"""Realisations of one Saxum/Yade comparison: the failure of a bonded packing is chaotic (a
relative change of 1e-9 in Y moves the peak of a 2,000-sphere UCS by several per cent in
either code), so single runs of the two codes can only agree within that scatter. Runs
compare.py K times on one packing with Y·(1 + 1e-9·k), k = 0, ±1, ±2, ..., into OUT/r<k>,
then prints the table of tabulate.py with the mean and standard deviation of each code.

    /usr/bin/python3 validation/yade/ensemble.py K SCENE OUT --packing FILE [compare options]
"""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
k, scene, out, rest = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
ks = [0] + [s * j for j in range(1, k) for s in (1, -1)][: k - 1]
dirs = []
for j in ks:
    d = os.path.join(out, "r%+d" % j)
    dirs.append(d)
    if os.path.exists(os.path.join(d, "result.json")):
        continue
    subprocess.run([sys.executable, os.path.join(HERE, "compare.py"), scene, d,
                    "--young-factor", repr(1.0 + 1e-9 * j)] + rest, check=True,
                   stdout=subprocess.DEVNULL)
subprocess.run([sys.executable, os.path.join(HERE, "tabulate.py"), "--stats"] + dirs, check=True)
