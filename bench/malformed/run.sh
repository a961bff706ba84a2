#!/bin/bash
# Every service of the mesh under a stream of malformed samples (bench/malformed/README.md):
#   1. the loopback mesh (deploy/mesh/loopback.yaml) on a map of the quick scenario's midday
#      sortie; a valid run recorded with `perennial record`: an upload (the ingest, the map store's
#      commit, the summarizer) and one sortie played frame by frame (play --step), the reference;
#   2. bench_malformed turns the recording into MINUTES of malformed samples on every channel, at
#      the rate each topic had (mutants the decoders refuse, and fuzz_cdr's corpus with --corpus);
#   3. `perennial replay` publishes them into the running mesh while the same sortie is played
#      again and again, and every service's VmRSS is sampled every 10 s;
#   4. report.py: the services' pids unchanged (no crash: launch would have restarted one), every
#      play equal to the reference pose for pose (no missed valid sample), VmRSS bounded, the
#      refusals each service counted; malformed.json and rss.png.
#   bench/malformed/run.sh [--minutes 10] [--out DIR] [--corpus DIR] [--control PLAYS]
# --control PLAYS plays the sortie PLAYS times with no malformed stream: the mesh's own
# repeatability, against which the plays under the stream are judged.
# Takes MINUTES + ~2 min. Exits non-zero when a service died, a play differed or VmRSS grew.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
MINUTES=10
OUT=$ROOT/build/bench/malformed
CORPUS=
CONTROL=0
while (($#)); do
  case $1 in
    --minutes) MINUTES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --corpus) CORPUS=$2; shift 2 ;;
    --control) CONTROL=$2; shift 2 ;;
    *) echo "bench/malformed/run.sh: unknown argument $1 (--minutes M, --out DIR, --corpus DIR, --control PLAYS)" >&2; exit 2 ;;
  esac
done
PY=${PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
# The binaries are copied: a rebuild during the run must not swap a service under it.
B=$OUT/bin
rm -rf "$B" && mkdir -p "$B"
cp "$ROOT"/build/bin/perennial "$ROOT"/build/bin/perennial-* "$ROOT"/build/bin/bench_malformed "$B"/
TAG=malformed-$$
LAUNCH=$ROOT/deploy/mesh/loopback.yaml
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

echo "== the quick scenario and a map of its midday sortie" >&2
[ -s "$OUT/sim/manifest.json" ] || "$B/perennial" simulate --scenario quick --seed 1 --quiet --out "$OUT/sim" > /dev/null
sortie() { ls "$OUT"/sim/sortie_0"$1"_*.mcap; }
rm -rf "$OUT/map.db" "$OUT/spool" "$OUT"/play_*.tum "$OUT"/play_*.json "$OUT"/play_*.log "$OUT/rss.csv"
"$B/perennial" map build --quiet --sortie "$(sortie 0)" --poses ground-truth --frames ::2 --out "$OUT/map.db" > /dev/null

echo "== the mesh (tag $TAG)" >&2
# The pose solver waits 10 s for a selection (default 1 s, then it solves on its cache) and for
# the odometry (default 1 s, then it goes on without): on a machine loaded by the stream a late
# answer or increment would change the poses, which is the subject of the fallbacks (tests/mesh),
# not of this benchmark, whose poses must equal the reference's exactly.
"$B/perennial" launch "$LAUNCH" --map "$OUT/map.db" --tag "$TAG" --bin-dir "$B" --set ingest.spool="$OUT/spool" \
  --set pose-solver-car-1.selection_timeout_ms=10000 --set pose-solver-car-1.input_wait_ms=10000 > "$OUT/launch.jsonl" 2> "$OUT/launch.log" &
pids+=($!)
"$B/perennial" status --wait 60 --launch "$LAUNCH" --tag "$TAG" > "$OUT/status_start.json"

echo "== the valid run, recorded: an upload, then a sortie played frame by frame" >&2
"$B/perennial" record --out "$OUT/valid.mcap" --tag "$TAG" --quiet > "$OUT/record.json" &
record=$!
sleep 2
"$B/perennial" upload --sortie "$(sortie 2)" --vehicle car-1 --tag "$TAG" --quiet > "$OUT/upload.json"
"$B/perennial" play --step --sortie "$(sortie 1)" --vehicle car-1 --tag "$TAG" --quiet \
  --trajectory "$OUT/reference.tum" --out "$OUT/reference.iterations.json" > "$OUT/reference.json"
sleep 1
kill -INT $record && wait $record

play() {  # play N: the sortie frame by frame, its trajectory and per-iteration records kept
  "$B/perennial" play --step --sortie "$(sortie 1)" --vehicle car-1 --tag "$TAG" --quiet \
    --trajectory "$OUT/play_$1.tum" --out "$OUT/play_$1.iterations.json" > "$OUT/play_$1.json" 2> "$OUT/play_$1.log" ||
    echo "play $1 failed" >&2
  echo "play $1 done" >&2
}
if ((CONTROL > 0)); then
  echo "== control: $CONTROL plays, no malformed stream" >&2
  rm -f "$OUT/malformed.mcap"
  echo '{"minutes": 0, "written": 0, "by_topic": {}, "corpus_files": 0}' > "$OUT/stream.json"
  "$PY" "$ROOT/bench/malformed/report.py" sample "$OUT/status_start.json" "$OUT/rss.csv" &
  sampler=$!
  pids+=($sampler)
  for ((i = 1; i <= CONTROL; i++)); do play $i; done
  "$B/perennial" status --listen 3 --tag "$TAG" > "$OUT/status_end.json"
  kill $sampler 2>/dev/null || true
  "$PY" "$ROOT/bench/malformed/report.py" report "$OUT" 0
  exit
fi

echo "== $MINUTES minutes of malformed samples" >&2
"$B/bench_malformed" --recording "$OUT/valid.mcap" --out "$OUT/malformed.mcap" --minutes "$MINUTES" \
  ${CORPUS:+--corpus "$CORPUS"} > "$OUT/stream.json"
topics=()  # bench_malformed's by_topic is keyed by DDS topic, as replay takes them
while read -r t; do topics+=(--topic "$t"); done < <("$PY" -c "
import json, sys
print('\n'.join(sorted(json.load(open(sys.argv[1]))['by_topic'])))" "$OUT/stream.json")

echo "== the stream into the mesh, the sortie played again and again, VmRSS every 10 s" >&2
"$PY" "$ROOT/bench/malformed/report.py" sample "$OUT/status_start.json" "$OUT/rss.csv" &
sampler=$!
pids+=($sampler)
"$B/perennial" replay "$OUT/malformed.mcap" "${topics[@]}" --tag "$TAG" --quiet > "$OUT/replay.json" 2> "$OUT/replay.log" &
replay=$!
i=0
while kill -0 $replay 2>/dev/null; do
  i=$((i + 1))
  play $i
done
replay_status=0
wait $replay || replay_status=$?
"$B/perennial" status --listen 3 --tag "$TAG" > "$OUT/status_end.json"
kill $sampler 2>/dev/null || true
"$PY" "$ROOT/bench/malformed/report.py" report "$OUT" "$replay_status"
