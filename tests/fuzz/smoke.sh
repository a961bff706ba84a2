#!/usr/bin/env bash
# smoke.sh FUZZER SECONDS WORK_DIR SEEDS REGRESSIONS: the CI smoke test of one fuzz target. Runs
# every seed and regression input, then fuzzes for SECONDS; new inputs and any crash go to
# WORK_DIR (the seed and regression folders are only read). Fails when the fuzzer finds a crash,
# a leak, a timeout or an out-of-memory, or cannot start.
set -euo pipefail
FUZZER=$1 SECONDS_TO_RUN=$2 WORK=$3 SEEDS=$4 REGRESSIONS=$5
rm -rf "$WORK"
mkdir -p "$WORK/corpus" "$WORK/artifacts"
status=0
"$FUZZER" -max_total_time="$SECONDS_TO_RUN" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$WORK/artifacts/" "$WORK/corpus" "$SEEDS" "$REGRESSIONS" 2>"$WORK/log" || status=$?
grep -E '^#[0-9]+.*(DONE|INITED)|^stat::' "$WORK/log" || true
if ((status != 0)); then
  tail -n 60 "$WORK/log"
  echo "smoke.sh: $(basename "$FUZZER") failed (exit $status); the input is in $WORK/artifacts/" >&2
  exit 1
fi
