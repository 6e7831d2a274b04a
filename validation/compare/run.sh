#!/usr/bin/env bash
# The DEM-vs-GPD comparison of docs/comparison.md: the shipped compare file in uniaxial
# compression (the calibration check: GPD's E, ν and UCS against the DEM cube's) and at
# σ3 = 5 MPa with σ2 = 5, 20 and 40 MPa; then the table of docs/comparison.md.
# Usage: validation/compare/run.sh [OUTDIR]   (default runs/comparison)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/comparison}
bin=target/release/saxum
cfg=configs/compare/cube-true-triaxial.ron
cargo build --release --quiet
mkdir -p "$out"
$bin compare $cfg --overwrite --out "$out/uniaxial" \
  --set 'loading=Uniaxial(axis: Y, rate: StrainRate(1.0))'
for s2 in 5 20 40; do
  $bin compare $cfg --overwrite --out "$out/s2-$s2" --set loading.sigma2=${s2}e6
done
python3 validation/compare/table.py "$out"/uniaxial "$out"/s2-5 "$out"/s2-20 "$out"/s2-40
