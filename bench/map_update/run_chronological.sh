#!/bin/bash
# Chronological map update over a simulated scenario: every sortie ingested in time order into a
# new map, summarized to BUDGET after each rich session (0: never), one JSON per sortie in OUT,
# then the plot (plot_chronological.py). The paper's budgets: 75000 (City), 150000 (Parking Lot).
#   bench/map_update/run_chronological.sh SCENARIO_DIR MAP BUDGET OUT
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 SCENARIO_DIR MAP BUDGET OUT" >&2; exit 2; }
SRC=$1 MAP=$2 BUDGET=$3 OUT=$4
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${PERENNIAL_BIN:-$ROOT/build/bin/perennial}
[ -e "$MAP" ] && { echo "$MAP exists; the run starts a new map" >&2; exit 2; }
mkdir -p "$OUT"
budget=()
[ "$BUDGET" != 0 ] && budget=(--budget "$BUDGET")
for sortie in "$SRC"/sortie_*.mcap; do
  name=$(basename "$sortie" .mcap)
  start=$(date +%s)
  "$BIN" ingest --quiet --map "$MAP" --sortie "$sortie" "${budget[@]}" > "$OUT/$name.json" 2> "$OUT/$name.err"
  echo "$name: $(( $(date +%s) - start )) s" >&2
done
python3 "$ROOT/bench/map_update/plot_chronological.py" "$OUT"
