#!/usr/bin/env bash
# bench/fuzz/run.sh [--minutes M] [--out DIR] [--targets "cdr mcap ..."] [--build DIR]
#
# The fuzzing benchmark: makes the seed corpora (tests/fuzz/seed_corpus.sh: our writers' files
# and the shared real data), then runs each fuzz target of the fuzz build (default build-fuzz/,
# configured with -DPERENNIAL_FUZZ=ON and clang; see tests/fuzz/README.md) for M minutes
# (default 15), one target at a time, at nice 10. The corpus each target grows is kept in
# DIR/corpus/fuzz_<target>/ (a second run starts from it), crashing inputs in
# DIR/crashes/fuzz_<target>/. A crash ends a libFuzzer run; the target is then started again on its
# corpus for the time left, so that one bug does not end the benchmark of its target.
# DIR/fuzz.json has per target: seconds run, executions, cov and ft (libFuzzer's last stats line),
# corpus size, and the crashes. Progress on stderr.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
MINUTES=15
OUT=/tmp/perennial-fuzz
BUILD=$ROOT/build-fuzz
TARGETS="cdr snapshot trajectory mcap scenario datasets options"
while (($#)); do
  case $1 in
    --minutes) MINUTES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --targets) TARGETS=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
for t in $TARGETS; do
  if [[ ! -x $BUILD/bin/fuzz_$t ]]; then
    echo "run.sh: $BUILD/bin/fuzz_$t is missing; build it first:" >&2
    echo "  cmake -S . -B build-fuzz -DPERENNIAL_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang" >&2
    echo "  cmake --build build-fuzz --target fuzz_all -j2" >&2
    exit 1
  fi
done

mkdir -p "$OUT/corpus" "$OUT/crashes" "$OUT/logs"
echo "run.sh: seed corpora in $OUT/seeds" >&2
"$ROOT/tests/fuzz/seed_corpus.sh" "$BUILD/bin/fuzz_make_seeds" "$OUT/seeds"

# Per target: a larger input limit only where real files are large (recordings).
max_len_of() { case $1 in mcap) echo 65536 ;; *) echo 0 ;; esac; }

for t in $TARGETS; do
  name=fuzz_$t
  corpus=$OUT/corpus/$name crashes=$OUT/crashes/$name
  mkdir -p "$corpus" "$crashes"
  budget=$((MINUTES * 60))
  start=$(date +%s)
  executions=0 runs=0 crash_count=0 cov=0 ft=0 corp_files=0 corp_bytes=0
  while :; do
    left=$((budget - ($(date +%s) - start)))
    ((left > 5)) || break
    runs=$((runs + 1))
    log=$OUT/logs/$name.$runs.log
    echo "run.sh: $name run $runs, ${left}s left" >&2
    args=(-max_total_time="$left" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
          -artifact_prefix="$crashes/" -close_fd_mask=1)
    max_len=$(max_len_of "$t")
    ((max_len == 0)) || args+=(-max_len="$max_len")
    status=0
    nice -n 10 "$BUILD/bin/$name" "${args[@]}" "$corpus" "$OUT/seeds/$name" \
      "$ROOT/tests/fuzz/regressions/$name" 2>"$log" || status=$?
    # Executions of this run: libFuzzer's final stats, or its last status line when it crashed.
    n=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -n 1)
    [[ -n $n ]] || n=$(grep -aoE '^#[0-9]+' "$log" | tail -n 1 | tr -d '#')
    executions=$((executions + ${n:-0}))
    last=$(grep -aE '^#[0-9]+.* cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/' "$log" | tail -n 1 || true)
    if [[ -n $last ]]; then
      cov=$(sed -E 's/.* cov: ([0-9]+) .*/\1/' <<<"$last")
      ft=$(sed -E 's/.* ft: ([0-9]+) .*/\1/' <<<"$last")
      corp_files=$(sed -E 's/.* corp: ([0-9]+)\/.*/\1/' <<<"$last")
      corp_bytes=$(sed -E 's/.* corp: [0-9]+\/([0-9]+[bKM]?b?).*/\1/' <<<"$last")
    fi
    if ((status == 0)); then break; fi
    crash_count=$((crash_count + 1))
    echo "run.sh: $name stopped (exit $status) after $n executions: $(grep -a -m1 -E 'ERROR|runtime error|terminate called' "$log" || true)" >&2
    ((crash_count < 50)) || break
  done
  seconds=$(($(date +%s) - start))
  kept=$(find "$corpus" -type f | wc -l)
  artifacts=$(find "$crashes" -type f -printf '"%f",' | sed 's/,$//')
  echo "run.sh: $name: ${seconds}s, $executions executions, cov $cov ft $ft, corpus $corp_files ($corp_bytes), $crash_count crashes" >&2
  mkdir -p "$OUT/results"
  printf '{"minutes_asked": %d, "seconds": %d, "executions": %d, "runs": %d, "cov": %d, "ft": %d, "corpus_inputs": %d, "corpus_size": "%s", "corpus_kept_files": %d, "crashes": %d, "crash_inputs": [%s]}\n' \
    "$MINUTES" "$seconds" "$executions" "$runs" "$cov" "$ft" "$corp_files" "$corp_bytes" "$kept" "$crash_count" "$artifacts" \
    >"$OUT/results/$name.json"
  # Rewritten after each target from every target's result in DIR (also those of earlier runs
  # of this script on other targets), so that an interrupted benchmark keeps what it measured.
  {
    echo "{"
    echo "  \"targets\": {"
    first=1
    for f in "$OUT"/results/fuzz_*.json; do
      ((first)) || echo ","
      first=0
      printf '    "%s": %s' "$(basename "$f" .json)" "$(cat "$f")"
    done
    echo
    echo "  }"
    echo "}"
  } >"$OUT/fuzz.json"
done
echo "run.sh: results in $OUT/fuzz.json" >&2
