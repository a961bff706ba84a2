#!/usr/bin/env bash
# Runs the tests of build/ with ctest (extra arguments go to ctest, e.g. -R QuickScenario) and
# prints how many ran, passed, failed and were skipped.
#
# In CI (CI=true) a test that did not run (skipped, disabled, or not started) fails the run, and so
# does a run that finds no test. ctest alone counts a skipped test as not failed, and
# gtest_discover_tests makes ctest mark a test skipped whenever its output holds "[  SKIPPED ]",
# whatever its exit code: a suite set-up that broke, or missing data, would leave CI green. The
# test executables fail a skip in CI on their own too (tests/support/src/main.cc); this check reads
# ctest's report, so that neither alone can let a skip through.
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=$ROOT/build
REPORT=$BUILD/Testing/ctest-junit.xml

in_ci=false
[[ "${CI:-}" == "true" ]] && in_ci=true
args=(--test-dir "$BUILD" --output-on-failure -j"$(nproc)" --timeout 600 --output-junit "$REPORT")
if $in_ci; then args+=(--no-tests=error); fi

rm -f "$REPORT"
status=0
ctest "${args[@]}" "$@" || status=$?

if [[ ! -s "$REPORT" ]]; then
  echo "deploy/ctest.sh: ctest wrote no report ($REPORT)" >&2
  if $in_ci; then exit 1; fi
  exit "$status"
fi
# One <testcase ... status="run|fail|notrun|disabled"> line per test (names and output are
# XML-escaped, so no other line starts so).
statuses() { grep -E "^[[:space:]]*<testcase .* status=\"($1)\">" "$REPORT"; }
count() { statuses "$1" | wc -l; }
passed=$(count run)
failed=$(count fail)
not_run=$(count notrun)
disabled=$(count disabled)
echo "tests: $((passed + failed)) ran, $passed passed, $failed failed," \
     "$not_run skipped or not run, $disabled disabled (report: $REPORT)"

if $in_ci && ((not_run + disabled > 0)); then
  echo "deploy/ctest.sh: FAILED: in CI (CI=true) every test must run, and these did not:" >&2
  statuses "notrun|disabled" |
    sed -E 's/^[[:space:]]*<testcase name="([^"]*)".* status="([a-z]+)">$/  \1 (\2)/' >&2
  status=1
fi
exit "$status"
