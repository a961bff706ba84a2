#!/bin/bash
# The paper's "regression": after a chronological run (run_chronological.sh), every sortie of the
# scenario localized again against the final map with Omega(f_0, 1.0), the policy the update's
# offline localization uses, so the figures compare with the ones each ingest step recorded
# against the map of its own time. One `perennial localize` JSON per sortie in OUT, then the plot
# (plot_regression.py CHRONOLOGICAL_OUT OUT).
#   bench/map_update/run_regression.sh SCENARIO_DIR FINAL_MAP CHRONOLOGICAL_OUT OUT
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 SCENARIO_DIR FINAL_MAP CHRONOLOGICAL_OUT OUT" >&2; exit 2; }
SRC=$1 MAP=$2 CHRONO=$3 OUT=$4
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${PERENNIAL_BIN:-$ROOT/build/bin/perennial}
[ -f "$MAP" ] || { echo "$MAP: no such map" >&2; exit 2; }
mkdir -p "$OUT"
sorties=("$SRC"/sortie_*.mcap)
i=0
for sortie in "${sorties[@]}"; do
  i=$((i + 1))
  name=$(basename "$sortie" .mcap)
  start=$(date +%s)
  "$BIN" localize --quiet --map "$MAP" --sortie "$sortie" --ranking f0 --sr 1.0 > "$OUT/$name.json" 2> "$OUT/$name.err"
  echo "[$i/${#sorties[@]}] $name: $(( $(date +%s) - start )) s" >&2
done
"${PYTHON:-python3}" "$ROOT/bench/map_update/plot_regression.py" "$CHRONO" "$OUT"
