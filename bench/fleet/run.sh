#!/usr/bin/env bash
# How many vehicles the cloud side (map store + landmark selector) sustains on one core at 12.5 Hz
# each, and at what selection latency (issue 11; README.md here).
#
#   bench/fleet/run.sh [--out DIR] [--scenario city] [--vehicles "1 10 25 50 75 100"] [--seconds 10]
#                      [--cloud-core 0] [--vehicle-core 1] [--max-landmarks M]
#
# 1. Simulates the scenario (seed 1), builds a map of its first sortie (every second frame).
# 2. Launches the cloud (bench/fleet/cloud.yaml: map store and landmark selector, Ω(f_rank, 0.2),
#    no cap) pinned to --cloud-core with taskset, and a vehicle (pose solver) beside it, and
#    records the requests while `perennial play --step` drives the second sortie.
# 3. For each N of --vehicles: build/bin/bench_fleet, pinned to --vehicle-core, replays those
#    requests as N vehicles against the same cloud, and prints vehicles, sustained, p50_ms,
#    p99_ms, cpu_cores.
# --max-landmarks M caps S_k at M landmarks (the selector's max_landmarks; default: none). The
# requests are recorded against the same selector, once per DIR: use a DIR per setting.
# Results in DIR (default build/fleet_bench): fleet_<N>.json, fleet.json (one row per N), the plot
# fleet.png (plot_fleet.py draws several DIRs in one).
# DDS stays on loopback without multicast, under a discovery tag of this run only.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=$ROOT/build/bin
PY=${PYTHON:-/usr/bin/python3}
OUT=$ROOT/build/fleet_bench SCENARIO=city VEHICLES="1 10 25 50 75 100" SECONDS_=10 CLOUD_CORE=0 VEHICLE_CORE=1 SETS=()
usage() { sed -n 2,16p "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while (($#)); do
  case $1 in
    --out) OUT=$2; shift 2 ;;
    --scenario) SCENARIO=$2; shift 2 ;;
    --vehicles) VEHICLES=$2; shift 2 ;;
    --seconds) SECONDS_=$2; shift 2 ;;
    --cloud-core) CLOUD_CORE=$2; shift 2 ;;
    --vehicle-core) VEHICLE_CORE=$2; shift 2 ;;
    --max-landmarks) SETS=(--set "landmark-selector.max_landmarks=$2"); shift 2 ;;
    -h|--help) usage ;;
    *) echo "run.sh: unknown argument $1" >&2; usage ;;
  esac
done
for b in perennial bench_fleet perennial-map-store perennial-landmark-selector perennial-pose-solver; do
  [[ -x $BIN/$b ]] || { echo "run.sh: $BIN/$b is missing (build first: deploy/build.sh)" >&2; exit 1; }
done
command -v taskset > /dev/null || { echo "run.sh: taskset is missing (util-linux)" >&2; exit 1; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
step() { echo "== fleet: $*" >&2; }

if [[ ! -f $OUT/map.db ]]; then
  step "simulate $SCENARIO (seed 1), map of its first sortie"
  rm -rf "$OUT/sim"
  "$BIN/perennial" simulate --scenario "$SCENARIO" --seed 1 --quiet --out "$OUT/sim" > "$OUT/simulate.json"
  "$BIN/perennial" map build --sortie "$(ls "$OUT"/sim/sortie_00_*.mcap)" --poses ground-truth --frames ::2 \
    --out "$OUT/map.db.tmp" > "$OUT/map_build.json"
  mv "$OUT/map.db.tmp" "$OUT/map.db"
fi
SORTIE=$(ls "$OUT"/sim/sortie_01_*.mcap)

export PERENNIAL_DDS_TAG="perennial-fleet-$$"
LAUNCH=""
RECORD=""
cleanup() {
  [[ -z $RECORD ]] || kill -INT "$RECORD" 2> /dev/null || true
  [[ -z $LAUNCH ]] || { kill -INT "$LAUNCH" 2> /dev/null || true; wait "$LAUNCH" 2> /dev/null || true; }
}
trap cleanup EXIT
step "launch the cloud on core $CLOUD_CORE (map store, landmark selector) and a vehicle's pose solver"
cp "$OUT/map.db" "$OUT/cloud_map.db"
taskset -c "$CLOUD_CORE" "$BIN/perennial" launch "$ROOT/bench/fleet/cloud.yaml" --map "$OUT/cloud_map.db" \
  --run-dir "$OUT/run" "${SETS[@]}" > "$OUT/launch.jsonl" 2> "$OUT/launch.log" &
LAUNCH=$!
"$BIN/perennial" status --wait 60 --launch "$ROOT/bench/fleet/cloud.yaml" > /dev/null

if [[ ! -f $OUT/requests.mcap ]]; then
  step "record the requests of $(basename "$SORTIE") played through the mesh (--step)"
  "$BIN/perennial" record --out "$OUT/requests.mcap.tmp" --topic perennial/localization/request --quiet \
    > "$OUT/record.json" 2> "$OUT/record.log" &
  RECORD=$!
  sleep 2  # the recorder's reader matches before the first request goes out
  taskset -c "$VEHICLE_CORE" "$BIN/perennial" play --sortie "$SORTIE" --vehicle car-1 --step --quiet \
    > "$OUT/play.json"
  sleep 1
  kill -INT "$RECORD"
  wait "$RECORD"
  RECORD=""
  mv "$OUT/requests.mcap.tmp" "$OUT/requests.mcap"
fi

for n in $VEHICLES; do
  step "$n vehicles"
  taskset -c "$VEHICLE_CORE" "$BIN/bench_fleet" --requests "$OUT/requests.mcap" --vehicles "$n" \
    --seconds "$SECONDS_" --json "$OUT/fleet_$n.json" > /dev/null
done
"$PY" "$ROOT/bench/fleet/plot_fleet.py" "$OUT/fleet.png" "$(basename "$OUT")=$OUT"
