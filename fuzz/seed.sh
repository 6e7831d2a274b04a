#!/bin/sh
# Fills fuzz/corpus/TARGET with the shipped inputs (scenes of tests/scenes and configs,
# packings, --set overrides of the docs) as the fuzzers' starting corpus. Run from anywhere;
# files already there are kept.
set -e
root=$(cd "$(dirname "$0")/.." && pwd)
c="$root/fuzz/corpus"
mkdir -p "$c/scene_parse" "$c/scene_set" "$c/xyzr_read"
for f in "$root"/tests/scenes/*/*.ron "$root"/configs/*.ron "$root"/configs/compare/*.ron; do
    [ -f "$f" ] && cp "$f" "$c/scene_parse/$(basename "$(dirname "$f")")-$(basename "$f")"
done
for f in $(find "$root/tests" "$root/configs" -name '*.xyzr'); do
    cp "$f" "$c/xyzr_read/$(basename "$f")"
done
# scene_set: first byte picks the scene (even: DEM packing, odd: GPD lattice), then one
# --set argument per line.
k=0
while IFS= read -r line; do
    pick=$((k % 2))
    printf "\\$(printf '%03o' "$pick")%s\n" "$line" > "$c/scene_set/seed-$k"
    k=$((k + 1))
done <<'SETS'
method.young=17e9
method.young=14e9
loading.rate="StrainRate(0.5)"
loading.rate=Velocity(0.01)
effects.1.lambda=0.3
effects.0=Gravity(g: (0.0, -9.81, 0.0))
specimen.count=2000
specimen.Packing.count=600
specimen.shape=Cylinder(radius: 0.025, height: 0.1, axis: 1)
specimen.spacing=0.02
stop.max_steps=10000
stop.max_strain=0.01
output.curve_every=10
seed=11
name="renamed"
method.damage.softening="Linear(strain_ratio: 3.0)"
material.density=2600.0
method.interaction=Range(1.5)
SETS
