#!/usr/bin/env bash
# Set up (install, configure, build), then run the whole test suite: the C++ tests through ctest,
# then the Python package's tests (pytest, in the virtual environment scripts/setup_python.sh makes).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
BUILD_DIR="$(cd "${BUILD_DIR:-$ROOT/build}" && pwd)"
VENV="${VENV:-$BUILD_DIR/venv}"
cd "$BUILD_DIR"
status=0
ctest --output-on-failure -j "$(nproc)" --timeout 900 || status=$?

start=$(date +%s)
BUILD_DIR="$BUILD_DIR" VENV="$VENV" "$ROOT/scripts/setup_python.sh"
SPECTRAL_CORR_CLI="$BUILD_DIR/bin/spectral_corr" SPECTRAL_EVAL_CLI="$BUILD_DIR/bin/spectral_eval" \
  "$VENV/bin/python" -m pytest -q -p no:cacheprovider "$ROOT/python/tests" || status=$?
echo "[test] Python package: set up and tested in $(( $(date +%s) - start )) s"
exit $status
