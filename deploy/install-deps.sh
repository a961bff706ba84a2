#!/usr/bin/env bash
# Installs everything Perennial needs to build, test and benchmark on Debian 12.
# Idempotent: re-running it on a machine that has everything changes nothing.
# Debian packages only (plus the npm packages of the MCAP cross-check test, pinned by
# tests/mcap_js/package-lock.json); nothing is downloaded at build or run time.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git ca-certificates
  cyclonedds-dev cyclonedds-tools
  libfastrtps-dev fastddsgen
  libeigen3-dev libopencv-dev libopencv-contrib-dev libceres-dev libopengv-dev
  coinor-libipopt-dev coinor-libcbc-dev liblpsolve55-dev libglpk-dev
  libprotobuf-dev protobuf-compiler
  libsqlite3-dev libzstd-dev liblz4-dev zlib1g-dev
  libyaml-cpp-dev libcli11-dev libspdlog-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libfuzzer-14-dev
  iproute2 openssl
  python3 python3-numpy python3-matplotlib
  nodejs npm
)

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node/npm may come from outside Debian on some images; accept those instead of the packages.
if command -v node >/dev/null && command -v npm >/dev/null; then
  filtered=()
  for p in "${missing[@]}"; do [[ $p == nodejs || $p == npm ]] || filtered+=("$p"); done
  missing=("${filtered[@]}")
fi
if ((${#missing[@]})); then
  echo "install-deps: installing ${#missing[@]} Debian packages: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all Debian packages present"
fi

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [[ -f "$ROOT/tests/mcap_js/package.json" ]]; then
  if [[ ! -d "$ROOT/tests/mcap_js/node_modules" ]]; then
    echo "install-deps: installing the MCAP reference reader (npm) for the cross-check test"
    (cd "$ROOT/tests/mcap_js" && npm ci --no-audit --no-fund --loglevel=error)
  fi
fi
