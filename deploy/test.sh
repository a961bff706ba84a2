#!/usr/bin/env bash
# Installs, builds and runs every test (unit, real-data, CLI and DDS-on-loopback integration tests).
# Tests that need ../shared/data (or PERENNIAL_DATA_DIR) say so and skip where it is absent; in CI
# (CI=true) they fail instead, and any skipped test fails the run (deploy/ctest.sh).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/deploy/build.sh"
"$ROOT/deploy/ctest.sh"
