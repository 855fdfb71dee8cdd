#!/usr/bin/env bash
# Set up (install, configure, build), then run the main job on the bundled default pair:
# spectral_corr on data/tube_pose_a.off -> data/tube_pose_b.off (same connectivity, so the
# ground truth is the identity), then spectral_eval to report its accuracy.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
"$ROOT/scripts/setup.sh"
OUT="$BUILD_DIR/demo"
mkdir -p "$OUT"
echo
echo "== spectral_corr data/tube_pose_a.off data/tube_pose_b.off -o $OUT/tube.map -v"
"$BUILD_DIR/bin/spectral_corr" "$ROOT/data/tube_pose_a.off" "$ROOT/data/tube_pose_b.off" \
  -o "$OUT/tube.map" --base-map "$OUT/tube.base" --viz "$OUT/tube" -v
echo
echo "== accuracy against the known ground truth (identity), Princeton measure"
"$BUILD_DIR/bin/spectral_eval" "$ROOT/data/tube_pose_a.off" "$ROOT/data/tube_pose_b.off" "$OUT/tube.map"
echo
echo "Map: $OUT/tube.map   base map: $OUT/tube.base   colored meshes: $OUT/tube_src.ply, $OUT/tube_dst.ply"
