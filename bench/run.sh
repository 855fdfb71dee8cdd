#!/usr/bin/env bash
# Dataset benchmark: spectral_corr vs pyFM on TOSCA (5k and full resolution) and FAUST (5k).
#   bench/run.sh [--quick] [--no-peer] [--datasets tosca_r5k,faust_r5k,tosca] [--jobs 1] [...]
# (all options: bench/run.sh --help). Creates bench/.venv from bench/requirements.txt when
# missing, builds the tools with ./scripts/setup.sh when build/bin/spectral_corr is absent, then
# runs bench/run_benchmark.py. Results: bench/results/<YYYY-MM-DD>/report.md (see bench/README.md).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
VENV="$HERE/.venv"
STAMP="$VENV/.requirements.installed"

if [ ! -x "$VENV/bin/python" ]; then
  echo "[bench] creating $VENV"
  python3 -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || ! cmp -s "$HERE/requirements.txt" "$STAMP"; then
  echo "[bench] installing bench/requirements.txt into $VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q -r "$HERE/requirements.txt"
  cp "$HERE/requirements.txt" "$STAMP"
fi

custom_bin=0
for a in "$@"; do case "$a" in --bin-dir|--bin-dir=*) custom_bin=1 ;; esac; done
if [ "$custom_bin" = 0 ] && { [ ! -x "$ROOT/build/bin/spectral_corr" ] || [ ! -x "$ROOT/build/bin/spectral_eval" ]; }; then
  echo "[bench] build/bin tools missing: running ./scripts/setup.sh"
  "$ROOT/scripts/setup.sh"
fi

exec "$VENV/bin/python" "$HERE/run_benchmark.py" "$@"
