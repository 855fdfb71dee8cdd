#!/usr/bin/env bash
# Set up (install, configure, build), then run the main job on the bundled default pair:
# spectral_corr on data/blob_pose_a.off -> data/blob_pose_b.off (same connectivity, so the
# ground truth is the identity), then spectral_eval to report its accuracy.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
"$ROOT/scripts/setup.sh"
OUT="$BUILD_DIR/demo"
mkdir -p "$OUT"
echo
echo "== spectral_corr data/blob_pose_a.off data/blob_pose_b.off -o $OUT/blob.map -v"
"$BUILD_DIR/bin/spectral_corr" "$ROOT/data/blob_pose_a.off" "$ROOT/data/blob_pose_b.off" \
  -o "$OUT/blob.map" --base-map "$OUT/blob.base" --viz "$OUT/blob" -v
echo
echo "== accuracy against the known ground truth (identity), Princeton measure"
"$BUILD_DIR/bin/spectral_eval" "$ROOT/data/blob_pose_a.off" "$ROOT/data/blob_pose_b.off" "$OUT/blob.map"
echo
echo "Map: $OUT/blob.map   base map: $OUT/blob.base   colored meshes: $OUT/blob_src.ply, $OUT/blob_dst.ply"
