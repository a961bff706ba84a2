#!/usr/bin/env bash
# tests/fuzz/ci.sh [BUILD_DIR]: the fuzz part of CI (.ci/run). Configures the fuzz build (clang,
# ASan, UBSan, libFuzzer; default build-fuzz/), builds only the fuzz targets and the libraries
# they link, and runs the smoke tests: each target fuzzes PERENNIAL_FUZZ_SMOKE_SECONDS (20 s) on
# its seed corpus and regression inputs. A crash, leak, timeout or build failure fails it.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD=${1:-$ROOT/build-fuzz}
start=$(date +%s)
mkdir -p "$BUILD"
cmake -S "$ROOT" -B "$BUILD" -DPERENNIAL_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
  -DCMAKE_BUILD_TYPE=Release ${PERENNIAL_CMAKE_ARGS:-} >"$BUILD/configure.log" 2>&1 ||
  { cat "$BUILD/configure.log"; exit 1; }
cmake --build "$BUILD" --target fuzz_all -j"$(nproc)"
built=$(date +%s)
ctest --test-dir "$BUILD" -L fuzz --output-on-failure --no-tests=error -j"$(nproc)" --timeout 300
echo "tests/fuzz/ci.sh: configure and build $((built - start)) s, smoke tests $(($(date +%s) - built)) s"
