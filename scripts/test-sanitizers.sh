#!/usr/bin/env bash
# Build the library, the tools and the whole test suite with AddressSanitizer + UndefinedBehavior-
# Sanitizer (option SPECTRAL_CORR_SANITIZE) in build-asan/, then run every test through ctest.
# Any sanitizer report fails the run: ASan aborts on the first error, UBSan halts (the build also
# passes -fno-sanitize-recover=undefined), and LeakSanitizer reports leaks at exit.
#
#   scripts/test-sanitizers.sh            # configure + build + ctest
#   JOBS=1 scripts/test-sanitizers.sh     # fewer parallel compile/test jobs (default: nproc)
#   ASAN_BUILD_DIR=/tmp/asan scripts/...  # another build directory
#
# Needs the packages of scripts/setup.sh (run that once first). Cost on the 2-core dev machine:
# see docs/robustness.md ("Sanitizers").
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${ASAN_BUILD_DIR:-$ROOT/build-asan}"
JOBS="${JOBS:-$(nproc)}"

t0=$(date +%s)
# Benchmarks are not run by ctest: leave them out of the (slow) sanitizer build.
cmake -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPECTRAL_CORR_SANITIZE=ON \
  -DSPECTRAL_CORR_BUILD_TESTS=ON -DSPECTRAL_CORR_BUILD_APPS=ON -DSPECTRAL_CORR_BUILD_BENCH=OFF >/dev/null
echo "[sanitizers] building $BUILD_DIR with ASan+UBSan (-j$JOBS; CGAL makes this slow)"
cmake --build "$BUILD_DIR" -j "$JOBS" >/dev/null
t1=$(date +%s)
echo "[sanitizers] build took $((t1 - t0)) s; running ctest"

cd "$BUILD_DIR"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
status=0
ctest --output-on-failure -j "$JOBS" --timeout 1800 || status=$?
t2=$(date +%s)
echo "[sanitizers] ctest took $((t2 - t1)) s (total $((t2 - t0)) s), exit $status"
exit $status
