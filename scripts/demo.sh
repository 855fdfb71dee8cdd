#!/usr/bin/env bash
# Set up (install, configure, build), then run the main job on the bundled default pair:
# spectral_corr on data/creature_a.off -> data/creature_b.off (an asymmetric four-legged creature
# in two poses, same connectivity, so the ground truth is the identity), then spectral_eval to
# report its accuracy.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
"$ROOT/scripts/setup.sh"
OUT="$BUILD_DIR/demo"
mkdir -p "$OUT"
SRC="$ROOT/data/creature_a.off" DST="$ROOT/data/creature_b.off"
echo
echo "== spectral_corr data/creature_a.off data/creature_b.off -o $OUT/creature.map -v"
"$BUILD_DIR/bin/spectral_corr" "$SRC" "$DST" -o "$OUT/creature.map" --base-map "$OUT/creature.base" \
  --viz "$OUT/creature" -v
echo
echo "== accuracy against the known ground truth (the identity on vertex indices), Princeton measure"
"$BUILD_DIR/bin/spectral_eval" "$SRC" "$DST" "$OUT/creature.map"
cat <<'TXT'

How to read it: for every vertex, the error is the geodesic distance on the target between the
vertex the map chose and the true one, divided by sqrt(surface area) (the Princeton measure).
"mean" is its average: 0 is perfect, 0.1 is the line above which a benchmark pair counts as
wrong; on TOSCA's real shapes our mean is about 0.03. "<=0.05 98.8%" means 98.8 % of the vertices
land within 0.05 of their true image.
TXT
echo "Map: $OUT/creature.map   base map: $OUT/creature.base   colored meshes (open in MeshLab): $OUT/creature_src.ply, $OUT/creature_dst.ply"
