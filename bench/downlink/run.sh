#!/bin/bash
# The downlink's figures of bench/downlink/README.md, in one command:
#   1. KITTI 07 (the shared data): a map from the even frames, the odd frames localized under each
#      budget (one sortie: a vehicle with an empty cache);
#   2. the simulated City, seed 2 (a seed no parameter was chosen on): the map grown by ingesting
#      its 26 sorties in time order at the paper's budget of 75,000 landmarks
#      (bench/map_update/run_chronological.sh), then all 26 sorties localized against it by one
#      vehicle that keeps its cache from sortie to sortie (--warm), under each budget, the budgets
#      split over two processes (one per core); and the same without --warm at 0 and 25 kB/s;
#   3. the plots (plot_downlink.py).
# Takes ~1 h on 2 cores (the City's map ~20 min, its runs ~20 min each pair). Results in OUT
# (default build/bench/downlink); the data folder is PERENNIAL_DATA_DIR (default ../shared/data).
#   bench/downlink/run.sh [OUT]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$ROOT/build/bench/downlink}
BIN=${PERENNIAL_BIN:-$ROOT/build/bin/perennial}
BENCH=$ROOT/build/bin/bench_downlink
DATA=${PERENNIAL_DATA_DIR:-$ROOT/../shared/data}
PY=${PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"

echo "== KITTI 07: map from the even frames, the odd frames localized under each budget" >&2
[ -s "$OUT/kitti07.mcap" ] || "$BIN" dataset import kitti "$DATA/kitti07" --out "$OUT/kitti07.mcap" > /dev/null
rm -f "$OUT/kitti07_map.db"
"$BIN" map build --quiet --sortie "$OUT/kitti07.mcap" --poses ground-truth --frames ::2 --out "$OUT/kitti07_map.db" > /dev/null
"$BENCH" --map "$OUT/kitti07_map.db" --sortie "$OUT/kitti07.mcap" --frames 1::2 --json "$OUT/kitti07.json" \
  | tee "$OUT/kitti07.txt"

echo "== City seed 2: 26 sorties, the map grown to 75,000 landmarks" >&2
if [ ! -s "$OUT/city2.db" ]; then
  rm -rf "$OUT/city2" "$OUT/city2_ingest"
  "$BIN" simulate --scenario city --seed 2 --out "$OUT/city2" > /dev/null
  PYTHON=$PY "$ROOT/bench/map_update/run_chronological.sh" "$OUT/city2" "$OUT/city2.db" 75000 "$OUT/city2_ingest"
fi
sorties=()
for s in "$OUT"/city2/sortie_*.mcap; do sorties+=(--sortie "$s"); done
echo "== City seed 2: the 26 sorties under each budget, one vehicle keeping its cache" >&2
"$BENCH" --map "$OUT/city2.db" "${sorties[@]}" --warm --budgets 0,25000,10000 --json "$OUT/city2_warm_a.json" \
  > "$OUT/city2_warm_a.txt" &
a=$!
"$BENCH" --map "$OUT/city2.db" "${sorties[@]}" --warm --budgets 0,100000,50000 --json "$OUT/city2_warm_b.json" \
  > "$OUT/city2_warm_b.txt"
wait $a
cat "$OUT/city2_warm_a.txt" "$OUT/city2_warm_b.txt"
echo "== City seed 2: each sortie from an empty cache" >&2
"$BENCH" --map "$OUT/city2.db" "${sorties[@]}" --budgets 0,25000 --json "$OUT/city2_cold.json" | tee "$OUT/city2_cold.txt"

"$PY" "$ROOT/bench/downlink/plot_downlink.py" "$OUT/kitti07.png" "$OUT/kitti07.json"
"$PY" "$ROOT/bench/downlink/plot_downlink.py" "$OUT/city2_warm.png" "$OUT/city2_warm_a.json" "$OUT/city2_warm_b.json"
