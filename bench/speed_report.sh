#!/usr/bin/env bash
# Speed in one command: the per-stage table against a baseline binary (with the peer, pyFM, timed
# in the same interleaved runs), then the scaling table against #V and the sample count.
#   bench/speed_report.sh BASELINE_BINARY [--no-peer] [--runs 3]
# Uses build/bin/spectral_corr (built by ./scripts/setup.sh when missing) and bench/.venv for the
# peer (created from bench/requirements.txt when missing, as bench/run.sh does). Prints Markdown.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: bench/speed_report.sh BASELINE_BINARY [--no-peer] [--runs N]" >&2; exit 2; }
BASELINE="$1"; shift
PEER=1 RUNS=3
while [ $# -gt 0 ]; do
  case "$1" in
    --no-peer) PEER=0 ;;
    --runs) RUNS="$2"; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$ROOT/build/bin/spectral_corr" ] || "$ROOT/scripts/setup.sh"
peer_args=()
if [ "$PEER" = 1 ]; then
  VENV="$HERE/.venv"
  if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import pyFM" 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q -r "$HERE/requirements.txt"
  fi
  peer_args=(--peer "$VENV/bin/python")
fi
echo "## Per stage, against $BASELINE$([ "$PEER" = 1 ] && echo " and the peer") ($(date -u +%F), $(git -C "$ROOT" rev-parse --short HEAD), $(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg))"
python3 "$HERE/speed.py" --bin "$ROOT/build/bin/spectral_corr" --baseline "$BASELINE" --runs "$RUNS" \
  --pairs tosca_r5k:cat0:cat1 tosca_r5k:michael0:michael1 faust_r5k:tr_reg_000:tr_reg_004 tosca:michael0:michael1 \
  "${peer_args[@]}"
echo
echo "## Scaling"
python3 "$HERE/scaling.py" --bin "$ROOT/build/bin/spectral_corr" --runs "$RUNS"
