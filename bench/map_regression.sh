#!/usr/bin/env bash
# Behaviour check for refactorings: run one spectral_corr binary over a fixed list of pairs and
# write one map per pair, so that two binaries can be diffed map by map.
#   bench/map_regression.sh BIN OUTDIR            # the 48 TOSCA 5k protocol pairs + first 20 FAUST 5k test pairs
#   bench/map_regression.sh --compare DIR_A DIR_B # same rows (comment lines aside) in every map?
# Extra spectral_corr options can be given in SC_OPTS (e.g. SC_OPTS="-t 1").
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DATA="${SC_SHARED_DATA:-$ROOT/../shared/data}"

if [ "${1:-}" = "--compare" ]; then
  a="$2"; b="$3"; same=0; differ=0; missing=0
  for fa in "$a"/*.map; do
    fb="$b/$(basename "$fa")"
    if [ ! -f "$fb" ]; then echo "missing in $b: $(basename "$fa")"; missing=$((missing + 1)); continue; fi
    if cmp -s <(grep -v '^#' "$fa") <(grep -v '^#' "$fb"); then same=$((same + 1));
    else echo "DIFFERENT: $(basename "$fa")"; differ=$((differ + 1)); fi
  done
  echo "maps compared: $((same + differ)), identical rows: $same, different: $differ, missing: $missing"
  [ "$differ" -eq 0 ] && [ "$missing" -eq 0 ]
  exit
fi

bin="$1"; out="$2"
[ -d "$DATA/tosca_r5k" ] || { echo "no benchmark data at $DATA" >&2; exit 2; }
mkdir -p "$out"
pairs=()
for cls in cat centaur david dog horse michael victoria wolf; do
  for f in "$DATA"/tosca_r5k/meshes/"$cls"*.off.gz; do
    n="$(basename "$f" .off.gz)"
    [ "$n" = "${cls}0" ] || pairs+=("tosca_r5k ${cls}0 $n")
  done
done
while read -r s d; do pairs+=("faust_r5k $s $d"); done < <(head -20 "$DATA/faust_r5k/test_pairs.txt")
i=0
for p in "${pairs[@]}"; do
  read -r set s d <<<"$p"
  i=$((i + 1))
  m="$out/${set}_${s}-${d}.map"
  [ -s "$m" ] && continue
  t0=$(date +%s.%N)
  "$bin" "$DATA/$set/meshes/$s.off.gz" "$DATA/$set/meshes/$d.off.gz" -o "$m" -q ${SC_OPTS:-}
  printf '[%d/%d] %s %s -> %s  %.1f s\n' "$i" "${#pairs[@]}" "$set" "$s" "$d" "$(echo "$(date +%s.%N) - $t0" | bc)"
done
