#!/bin/bash
# The chaos benchmark of bench/chaos/README.md in one command: the quick scenario simulated
# (seed 1; the kills do not depend on it), then bench_chaos SIGKILLs `perennial ingest` at random
# instants until N kills, checking the map after each, and the plot of where the kills fell.
#   bench/chaos/run.sh [--kills N] [--out DIR] [--span F] [--seed S]
# Defaults: 1000 kills, build/bench/chaos, kill instants uniform over 1.25 times each ingest's
# uninterrupted duration, seed 1. Takes ~45 min for 1000 kills on 2 cores. Exits non-zero when a map was found corrupt or partial, or a run did not
# end as the uninterrupted one.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
KILLS=1000
OUT=$ROOT/build/bench/chaos
SPAN=1.25
SEED=1
while (($#)); do
  case $1 in
    --kills) KILLS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --span) SPAN=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    *) echo "bench/chaos/run.sh: unknown argument $1 (--kills N, --out DIR, --span F, --seed S)" >&2; exit 2 ;;
  esac
done
BIN=${PERENNIAL_BIN:-$ROOT/build/bin/perennial}
BENCH=$ROOT/build/bin/bench_chaos
PY=${PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
[ -s "$OUT/sim/manifest.json" ] || "$BIN" simulate --scenario quick --seed 1 --quiet --out "$OUT/sim" > /dev/null
status=0
"$BENCH" --sim "$OUT/sim" --out "$OUT" --bin "$BIN" --kills "$KILLS" --span "$SPAN" --seed "$SEED" || status=$?
if [ -s "$OUT/chaos.json" ]; then
  "$PY" "$ROOT/bench/chaos/plot_chaos.py" "$OUT/chaos.json" "$OUT/chaos.png"
fi
exit $status
