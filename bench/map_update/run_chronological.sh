#!/bin/bash
# Chronological map update over a simulated scenario: every sortie ingested in time order into a
# new map, summarized to BUDGET after each rich session (0: never), one JSON per sortie in OUT,
# then the plot (plot_chronological.py). The paper's budgets: 75000 (City), 150000 (Parking Lot).
# Arguments after OUT go to every `perennial ingest` (e.g. --min-localized 0.95). PYTHON names the
# interpreter of the plot (default python3; it needs matplotlib).
#   bench/map_update/run_chronological.sh SCENARIO_DIR MAP BUDGET OUT [INGEST_OPTION...]
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: $0 SCENARIO_DIR MAP BUDGET OUT [INGEST_OPTION...]" >&2; exit 2; }
SRC=$1 MAP=$2 BUDGET=$3 OUT=$4
shift 4
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${PERENNIAL_BIN:-$ROOT/build/bin/perennial}
[ -e "$MAP" ] && { echo "$MAP exists; the run starts a new map" >&2; exit 2; }
mkdir -p "$OUT"
budget=()
[ "$BUDGET" != 0 ] && budget=(--budget "$BUDGET")
sorties=("$SRC"/sortie_*.mcap)
i=0
for sortie in "${sorties[@]}"; do
  i=$((i + 1))
  name=$(basename "$sortie" .mcap)
  start=$(date +%s)
  "$BIN" ingest --quiet --map "$MAP" --sortie "$sortie" "${budget[@]}" "$@" > "$OUT/$name.json" 2> "$OUT/$name.err"
  echo "[$i/${#sorties[@]}] $name: $(( $(date +%s) - start )) s" >&2
done
"${PYTHON:-python3}" "$ROOT/bench/map_update/plot_chronological.py" "$OUT"
