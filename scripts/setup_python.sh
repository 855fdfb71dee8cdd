#!/usr/bin/env bash
# Sets up the Python package: a virtual environment ($VENV, default $BUILD_DIR/venv) with
# python/requirements.txt, then `pip install .` of spectral_corr linked against the library that
# scripts/setup.sh built in $BUILD_DIR (SPECTRAL_CORR_PREBUILT_DIR), so only the binding compiles.
# Installs the Debian packages it needs (python3, python3-venv, python3-dev) when they are missing.
# Idempotent: a second run rebuilds only what changed (the pip build tree is $BUILD_DIR/python).
# Run scripts/setup.sh first (test.sh does); `source "$VENV/bin/activate"` to use the package.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
BUILD_DIR="$(cd "$BUILD_DIR" && pwd)"
VENV="${VENV:-$BUILD_DIR/venv}"
PYTHON="${PYTHON:-python3}"

if [ ! -f "$BUILD_DIR/spectral_corrTargets.cmake" ] || [ ! -f "$BUILD_DIR/libspectral_corr.a" ]; then
  echo "[setup_python] no built library in $BUILD_DIR: run scripts/setup.sh first" >&2
  exit 1
fi

has_headers='import os, sysconfig; raise SystemExit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))'
missing=()
command -v "$PYTHON" >/dev/null || { missing+=(python3); PYTHON=python3; }
if [ ${#missing[@]} -eq 0 ]; then
  "$PYTHON" -c "import venv, ensurepip" 2>/dev/null || missing+=(python3-venv)
  "$PYTHON" -c "$has_headers" 2>/dev/null || missing+=(python3-dev)
else
  missing+=(python3-venv python3-dev)
fi
if [ ${#missing[@]} -gt 0 ]; then
  source "$ROOT/scripts/apt_install.sh"
  apt_install setup_python "${missing[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup_python] creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
# `python -m pip`, not bin/pip: a script's #! line breaks when the path is long
"$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/python/requirements.txt"
echo "[setup_python] building and installing the spectral_corr package"
# (through ccache when installed; paths relative to the checkout, so another clone hits too)
CCACHE_BASEDIR="${CCACHE_BASEDIR:-$ROOT}" CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-$(nproc)}" \
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation \
  -C cmake.define.SPECTRAL_CORR_PREBUILT_DIR="$BUILD_DIR" -C build-dir="$BUILD_DIR/python" "$ROOT"
