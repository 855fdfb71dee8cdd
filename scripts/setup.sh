#!/usr/bin/env bash
# Installs what is missing (Debian packages), then configures and builds Release into build/.
# Idempotent: skips packages already installed and lets CMake rebuild only what changed.
# Sourced by demo.sh and test.sh; can also be run on its own.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"

PACKAGES=(cmake g++ make pkg-config zlib1g-dev libeigen3-dev libspectra-dev libopenmesh-dev
          libflann-dev liblz4-dev libcli11-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev catch2)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  source "$ROOT/scripts/apt_install.sh"
  apt_install setup "${missing[@]}"
fi

if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  echo "[setup] configuring $BUILD_DIR"
  cmake -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release ${CMAKE_EXTRA_ARGS:-} >/dev/null
fi
echo "[setup] building (this takes a few minutes the first time)"
cmake --build "$BUILD_DIR" -j "$(nproc)" -- --no-print-directory 2>&1 | grep -E "error|warning: unused|Error|\[100%\]" || true
# grep hides the noise; the build's own status decides
cmake --build "$BUILD_DIR" -j "$(nproc)" >/dev/null
