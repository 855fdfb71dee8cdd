#!/usr/bin/env bash
# The 48-pair TOSCA 5k protocol (each class's null shape against every other shape of the class,
# as in map_regression.sh) as one `spectral_corr batch` against 48 separate `spectral_corr` runs,
# same binary, same machine, runs interleaved; then checks the maps are byte-identical.
#   bench/batch_speedup.sh BIN WORKDIR [ROUNDS]      (ROUNDS of each variant, default 1)
# Variants (VARIANTS picks and orders them; default "separate batch batch_cold_cache
# batch_warm_cache"): separate (48 processes, default threads), batch (default: pairs side by
# side), batch_j1 (one pair at a time, all threads inside it), batch_cold_cache (--cache on an
# empty cache: writes it), batch_warm_cache (the same again: loads it). Times: wall and CPU
# (user + sys of all its processes: robust on a busy machine).
# Extra method options for every run can be given in SC_OPTS. Writes WORKDIR/times.csv.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DATA="$(realpath "${SC_SHARED_DATA:-$ROOT/../shared/data}")"
bin="$(realpath "$1")"; work="$2"; rounds="${3:-1}"
[ -d "$DATA/tosca_r5k" ] || { echo "no benchmark data at $DATA" >&2; exit 2; }
mkdir -p "$work"
pairs="$work/pairs.txt"
: > "$pairs"
for cls in cat centaur david dog horse michael victoria wolf; do
  for f in "$DATA"/tosca_r5k/meshes/"$cls"*.off.gz; do
    n="$(basename "$f" .off.gz)"
    [ "$n" = "${cls}0" ] || echo "$DATA/tosca_r5k/meshes/${cls}0.off.gz $f" >> "$pairs"
  done
done
echo "$(wc -l < "$pairs") pairs in $pairs"

separate() {  # one process per pair, maps named as the batch names them
  local out="$1"; rm -rf "$out"; mkdir -p "$out"
  while read -r s d; do
    "$bin" "$s" "$d" -o "$out/$(basename "$s" .off.gz)-$(basename "$d" .off.gz).map.txt" -q ${SC_OPTS:-}
  done < "$pairs"
}
batch() {  # batch OUT [extra options]
  local out="$1"; shift; rm -rf "$out"
  "$bin" batch "$pairs" -o "$out" -q ${SC_OPTS:-} "$@"
}
export -f separate batch; export bin pairs SC_OPTS

# wall time and CPU time (user + sys of every process of the variant: robust on a busy machine)
echo "variant,round,wall_s,cpu_s" > "$work/times.csv"
for r in $(seq 1 "$rounds"); do
  rm -rf "$work/cache"
  for v in ${VARIANTS:-separate batch batch_cold_cache batch_warm_cache}; do
    case $v in
      separate) cmd="separate $work/separate" ;;
      batch) cmd="batch $work/batch" ;;
      batch_j1) cmd="batch $work/batch_j1 -j 1" ;;
      batch_cold_cache|batch_warm_cache) cmd="batch $work/$v --cache $work/cache" ;;
    esac
    /usr/bin/time -o "$work/time.txt" -f "%e %U %S" bash -c "$cmd"
    read -r wall user sys < "$work/time.txt"
    echo "$v,$r,$wall,$(echo "$user + $sys" | bc)" >> "$work/times.csv"
    printf '%-16s round %d: %7.1f s wall, %7.1f s CPU\n' "$v" "$r" "$wall" "$(echo "$user + $sys" | bc)"
  done
done

# identical maps, byte for byte (the headers name the same paths and options)
status=0
for v in ${VARIANTS:-separate batch batch_cold_cache batch_warm_cache}; do
  [ "$v" = separate ] && continue
  same=0; differ=0
  for f in "$work/separate"/*.map.txt; do
    if cmp -s "$f" "$work/$v/$(basename "$f")"; then same=$((same + 1)); else differ=$((differ + 1)); echo "DIFFERENT: $v $(basename "$f")"; fi
  done
  echo "$v: $same maps byte-identical to the separate runs, $differ different"
  [ "$differ" -eq 0 ] || status=1
done
python3 - "$work/times.csv" <<'EOF'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
variants = list(dict.fromkeys(r["variant"] for r in rows))
med = {k: {v: statistics.median(float(r[k]) for r in rows if r["variant"] == v) for v in variants}
       for k in ("wall_s", "cpu_s")}
for v in variants:
    w, c = med["wall_s"][v], med["cpu_s"][v]
    print(f"{v:16s} wall {w:7.1f} s ({med['wall_s']['separate'] / w:4.2f}x)   "
          f"CPU {c:7.1f} s ({med['cpu_s']['separate'] / c:4.2f}x)")
EOF
exit $status
