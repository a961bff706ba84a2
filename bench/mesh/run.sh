#!/usr/bin/env bash
# One localization iteration through the service mesh against the same step in one process, with
# Cyclone DDS's own round trip on this machine (ddsperf) as the floor; see README.md here.
#   bench/mesh/run.sh [--out DIR] [--scenario quick] [--sortie-index 1] [--runs 3] [--reps 2]
#                     [--ddsperf-seconds 5] [--secured-runs N]
# Uses build/bin (built already), ddsperf (cyclonedds-tools) and /usr/bin/python3; DDS stays on
# loopback without multicast, under discovery tags of this run only. --secured-runs N (default
# --runs; 0: none) plays as many times through the same mesh run secured (deploy/security/
# make-fleet.sh, openssl), for the cost of DDS Security. Results in DIR (default build/mesh_bench):
# mesh_bench.json and the pieces it is made of; the table on stdout, progress on stderr.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=$ROOT/build/mesh_bench SCENARIO=quick INDEX=1 RUNS=3 REPS=2 DDS_SECONDS=5 SECURED_RUNS=
usage() { sed -n 2,10p "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while (($#)); do
  case $1 in
    --out) OUT=$2; shift 2 ;;
    --scenario) SCENARIO=$2; shift 2 ;;
    --sortie-index) INDEX=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --reps) REPS=$2; shift 2 ;;
    --ddsperf-seconds) DDS_SECONDS=$2; shift 2 ;;
    --secured-runs) SECURED_RUNS=$2; shift 2 ;;
    -h|--help) usage ;;
    *) echo "run.sh: unknown argument $1" >&2; usage ;;
  esac
done
[[ $INDEX =~ ^[1-9][0-9]*$ ]] || { echo "run.sh: --sortie-index must be >= 1 (sortie 0 builds the map)" >&2; exit 2; }
SECURED_RUNS=${SECURED_RUNS:-$RUNS}
[[ $SECURED_RUNS =~ ^[0-9]+$ ]] || { echo "run.sh: --secured-runs must be a whole number" >&2; exit 2; }
# The bytes a play puts on the wire are counted on the loopback interface (lo's tx counter: every
# datagram once). Machine-wide, lo also carries other processes' traffic, so the benchmark runs in
# a network namespace of its own where one can be made (root, or user namespaces): its lo carries
# this benchmark's DDS traffic and nothing else.
if [[ -z ${PERENNIAL_MESH_BENCH_NETNS:-} ]] && unshare -n true 2> /dev/null; then
  exec unshare -n env PERENNIAL_MESH_BENCH_NETNS=1 "$0" "$@"
fi
LO_PRIVATE=false
if [[ -n ${PERENNIAL_MESH_BENCH_NETNS:-} ]]; then
  ip link set lo up
  LO_PRIVATE=true
else
  echo "run.sh: no network namespace of its own (unshare -n failed): the loopback byte counts include other processes' traffic" >&2
fi
# /proc/net/dev is the reading process's namespace's (/sys/class/net is the one sysfs was mounted in).
lo_counters() { awk '$1 == "lo:" { printf "{\"tx_bytes\": %s, \"tx_packets\": %s}\n", $10, $11 }' /proc/net/dev; }
BIN=$ROOT/build/bin
PY=/usr/bin/python3
HELPER=$ROOT/bench/mesh/mesh_bench.py
LAUNCH_FILE=$ROOT/deploy/mesh/loopback.yaml
DDS_XML=$ROOT/deploy/cyclonedds/loopback.xml
for exe in perennial perennial-map-store perennial-landmark-selector perennial-ingest perennial-summarizer \
           perennial-camera-frontend perennial-odometry perennial-pose-solver; do
  [[ -x $BIN/$exe ]] || { echo "run.sh: $BIN/$exe is missing (build first: deploy/build.sh)" >&2; exit 1; }
done
command -v ddsperf > /dev/null || { echo "run.sh: ddsperf is missing (apt-get install cyclonedds-tools)" >&2; exit 1; }
((SECURED_RUNS == 0)) || command -v openssl > /dev/null \
  || { echo "run.sh: openssl is missing (apt-get install openssl), or run with --secured-runs 0" >&2; exit 1; }
[[ -x $PY ]] || { echo "run.sh: $PY is missing" >&2; exit 1; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
cd "$ROOT"
step() { echo "== $*" >&2; }
LOAD_START=$(cut -d' ' -f1-3 /proc/loadavg)

step "simulate $SCENARIO (seed 1), a map from sortie_00 (ground-truth poses, every second frame)"
rm -rf "$OUT/scenario" "$OUT/map.db" "$OUT/mesh_map.db" "$OUT/secured_map.db" "$OUT/fleet" "$OUT"/in_process*.json \
  "$OUT"/play_*.json "$OUT"/secured_play_*.json "$OUT"/ddsperf_* "$OUT/mesh_bench.json"
"$BIN/perennial" simulate --scenario "$SCENARIO" --seed 1 --out "$OUT/scenario" > "$OUT/simulate.json"
"$BIN/perennial" map build --sortie "$OUT"/scenario/sortie_00_*.mcap --poses ground-truth --frames ::2 \
  --out "$OUT/map.db" > "$OUT/map_build.json"
SORTIE=$(ls "$OUT"/scenario/sortie_"$(printf %02d "$INDEX")"_*.mcap 2> /dev/null | head -1 || true)
[[ -n $SORTIE ]] || { echo "run.sh: the scenario has no sortie $INDEX" >&2; exit 1; }
FRAME_BYTES=$("$BIN/perennial" mcap cat "$SORTIE" --topic /features \
  | "$PY" -c 'import sys, json, statistics; print(round(statistics.median(json.loads(l)["size"] for l in sys.stdin)))')

step "the mesh: perennial launch deploy/mesh/loopback.yaml; then $RUNS runs, each $REPS x perennial localize --ranking frank --sr 0.2 (in process: the selection and the match and solve, each timed by localize) and one perennial play --step (through the mesh), so both see the same load"
TAG="perennial-bench-mesh-$$"
cp "$OUT/map.db" "$OUT/mesh_map.db"
PERENNIAL_DDS_TAG=$TAG "$BIN/perennial" launch "$LAUNCH_FILE" --map "$OUT/mesh_map.db" --tag "$TAG" \
  > "$OUT/launch.jsonl" 2> "$OUT/launch.log" &
LAUNCH_PID=$!
stop_launch() {
  if [[ -n ${LAUNCH_PID:-} ]]; then
    kill -INT "$LAUNCH_PID" 2> /dev/null || true
    wait "$LAUNCH_PID" 2> /dev/null || true
    LAUNCH_PID=
  fi
}
PONG_PID=
stop_pong() {
  if [[ -n $PONG_PID ]]; then
    kill -INT "$PONG_PID" 2> /dev/null || true
    wait "$PONG_PID" 2> /dev/null || true
    PONG_PID=
  fi
}
trap 'stop_pong; stop_launch' EXIT
"$BIN/perennial" status --wait 60 --launch "$LAUNCH_FILE" --tag "$TAG" > "$OUT/status.json" \
  || { echo "run.sh: the mesh did not come up within 60 s (see $OUT/launch.log)" >&2; exit 1; }
for ((i = 1; i <= RUNS; i++)); do
  "$PY" "$HELPER" time-localize "$OUT/in_process_$i.json" "$REPS" -- \
    "$BIN/perennial" localize --map "$OUT/map.db" --sortie "$SORTIE" --ranking frank --sr 0.2
  before=$(lo_counters)
  "$BIN/perennial" play --sortie "$SORTIE" --vehicle car-1 --step --quiet --ranking frank --sr 0.2 --tag "$TAG" \
    --out "$OUT/play_$i.json" > "$OUT/play_$i.summary.json"
  echo "{\"before\": $before, \"after\": $(lo_counters)}" > "$OUT/play_$i.lo.json"
  "$PY" -c 'import json, sys; d = json.load(open(sys.argv[1])); l = d["latency_ms"]
print("mesh_bench: play %s: %d/%d localized, latency p50 %.3f p99 %.3f ms, %.0f B/iteration"
      % (sys.argv[2], d["localized"], d["frames"], l["p50"], l["p99"], d["downlink_bytes_per_iteration"]), file=sys.stderr)' \
    "$OUT/play_$i.summary.json" "$i/$RUNS"
done
"$BIN/perennial" status --tag "$TAG" > "$OUT/status_after.json"
stop_launch

if ((SECURED_RUNS > 0)); then
  step "the same mesh secured: deploy/security/make-fleet.sh, perennial launch --security; then $SECURED_RUNS x perennial play --step with car-1's credentials"
  "$ROOT/deploy/security/make-fleet.sh" --out "$OUT/fleet" --vehicle car-1 2> "$OUT/fleet.log"
  STAG="perennial-bench-mesh-secured-$$"
  cp "$OUT/map.db" "$OUT/secured_map.db"
  PERENNIAL_DDS_TAG=$STAG "$BIN/perennial" launch "$LAUNCH_FILE" --security "$OUT/fleet" --map "$OUT/secured_map.db" \
    --tag "$STAG" > "$OUT/secured_launch.jsonl" 2> "$OUT/secured_launch.log" &
  LAUNCH_PID=$!
  "$BIN/perennial" status --wait 60 --launch "$LAUNCH_FILE" --tag "$STAG" --dds "$OUT/fleet/operator.xml" \
    > "$OUT/secured_status.json" \
    || { echo "run.sh: the secured mesh did not come up within 60 s (see $OUT/secured_launch.log)" >&2; exit 1; }
  for ((i = 1; i <= SECURED_RUNS; i++)); do
    before=$(lo_counters)
    "$BIN/perennial" play --sortie "$SORTIE" --vehicle car-1 --step --quiet --ranking frank --sr 0.2 --tag "$STAG" \
      --dds "$OUT/fleet/car-1.xml" --out "$OUT/secured_play_$i.json" > "$OUT/secured_play_$i.summary.json"
    echo "{\"before\": $before, \"after\": $(lo_counters)}" > "$OUT/secured_play_$i.lo.json"
    "$PY" -c 'import json, sys; d = json.load(open(sys.argv[1])); l = d["latency_ms"]
print("mesh_bench: secured play %s: %d/%d localized, latency p50 %.3f p99 %.3f ms" % (sys.argv[2], d["localized"], d["frames"], l["p50"], l["p99"]), file=sys.stderr)' \
      "$OUT/secured_play_$i.summary.json" "$i/$SECURED_RUNS"
  done
  stop_launch
fi

SEL_BYTES=$("$PY" -c 'import json, sys; print(round(json.load(open(sys.argv[1]))["downlink_bytes_per_iteration"]))' \
  "$OUT/play_1.summary.json")
step "ddsperf round trips on loopback (deploy/cyclonedds/loopback.xml), ${DDS_SECONDS} s each: 64 B, one selection ($SEL_BYTES B), one feature frame ($FRAME_BYTES B)"
for spec in "64B:64" "selection_size:$SEL_BYTES" "frame_size:$FRAME_BYTES"; do
  name=${spec%%:*} size=${spec#*:}
  export CYCLONEDDS_URI="file://$DDS_XML,<Discovery><Tag>perennial-bench-ddsperf-$$-$name</Tag></Discovery>"
  ddsperf pong waitset > "$OUT/ddsperf_${name}_pong.out" 2>&1 &
  PONG_PID=$!
  ddsperf -D $((DDS_SECONDS + 1)) -Qminmatch:1 -Qinitwait:10 ping size "$size" waitset \
    > "$OUT/ddsperf_${name}_ping.out" 2>&1 \
    || { echo "run.sh: ddsperf ping ($name) failed, see $OUT/ddsperf_${name}_ping.out" >&2; exit 1; }
  stop_pong
  unset CYCLONEDDS_URI
  "$PY" "$HELPER" ddsperf "$OUT/ddsperf_${name}_ping.out" "$size" "$OUT/ddsperf_$name.json"
  "$PY" -c 'import json, sys; d = json.load(open(sys.argv[1]))
print("mesh_bench: ddsperf %s: round trip p50 %.1f us, p99 %.1f us" % (sys.argv[2], d["p50"], d["p99"]), file=sys.stderr)' \
    "$OUT/ddsperf_$name.json" "$name"
done
trap - EXIT

LOAD_END=$(cut -d' ' -f1-3 /proc/loadavg)
DDSPERF_VERSION=$(dpkg-query -W -f '${Version}' cyclonedds-tools 2> /dev/null || echo unknown)
"$PY" - "$OUT/meta.json" <<EOF
import json, os, platform, sys
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "")
json.dump({
    "command": "bench/mesh/run.sh --out $OUT --scenario $SCENARIO --sortie-index $INDEX --runs $RUNS --reps $REPS --ddsperf-seconds $DDS_SECONDS --secured-runs $SECURED_RUNS",
    "scenario": "$SCENARIO", "sortie": "$SORTIE", "runs": $RUNS, "feature_frame_bytes": $FRAME_BYTES,
    "secured_runs": $SECURED_RUNS, "lo_private": $([[ $LO_PRIVATE == true ]] && echo True || echo False),
    "machine": {"nproc": $(nproc), "cpu": cpu, "kernel": platform.release(),
                "loadavg_start": "$LOAD_START", "loadavg_end": "$LOAD_END",
                "ddsperf": "$DDSPERF_VERSION"},
}, open(sys.argv[1], "w"), indent=1)
EOF
"$PY" "$HELPER" report "$OUT"
echo "run.sh: results in $OUT/mesh_bench.json" >&2
