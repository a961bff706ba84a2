#!/usr/bin/env bash
# seed_corpus.sh MAKE_SEEDS OUT_DIR: the seed corpus of every fuzz target, in OUT_DIR/fuzz_<target>/:
# what our writers make (MAKE_SEEDS, the fuzz_make_seeds executable: CDR samples, recordings,
# map payloads, trajectories, scenarios) and the shared real files (PERENNIAL_DATA_DIR, default
# ../shared/data), read from there and copied into OUT_DIR only, never into the repository.
# Files the targets read whole are copied; multi-file inputs (a dataset folder) are packed in the
# target's format (fuzz_datasets.cc), cut to their first lines so that seeds stay small enough to
# mutate quickly. Without the shared data it says so and goes on, except in CI (CI=true).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
MAKE_SEEDS=$1
OUT=$2
D=${PERENNIAL_DATA_DIR:-$ROOT/../shared/data}

rm -rf "$OUT"
mkdir -p "$OUT"
"$MAKE_SEEDS" "$OUT"
for t in cdr mcap datasets trajectory scenario snapshot options; do mkdir -p "$OUT/fuzz_$t"; done

# The repository's own files: the small seeds written for this (tests/fuzz/corpus/), the
# scenarios, and the launch files, whose services carry their options inline.
for dir in "$ROOT"/tests/fuzz/corpus/fuzz_*/; do cp "$dir"* "$OUT/$(basename "$dir")/"; done
cp "$ROOT"/libs/sim/scenarios/*.yaml "$OUT/fuzz_scenario/"
cp "$ROOT"/deploy/mesh/*.yaml "$OUT/fuzz_options/"

if [[ ! -d $D ]]; then
  echo "seed_corpus.sh: no shared data at $D: seeds from our writers only" >&2
  if [[ ${CI:-} == true ]]; then exit 1; fi
  exit 0
fi

# Byte 0 of each packed input selects the reader (see each target's comment).
pack() {  # pack OUT SELECTOR FILE...; a file "-" is an empty part
  local out=$1 selector=$2 first=1
  shift 2
  {
    printf "\\x$selector"
    for f in "$@"; do
      ((first)) || printf '\0'
      first=0
      if [[ $f != - ]]; then cat "$f"; fi
    done
  } >"$out"
}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
cut_lines() { head -n "$2" "$1" >"$TMP/$3"; echo "$TMP/$3"; }

# fuzz_mcap: a real ROS 2 recording (zstd chunks, ros2msg schemas), whole and cut short (a
# recorder that died: no summary, a truncated chunk).
cp "$D/mcap/nav2_turtlebot.mcap" "$OUT/fuzz_mcap/nav2_turtlebot.mcap"
head -c 65536 "$D/mcap/nav2_turtlebot.mcap" >"$OUT/fuzz_mcap/nav2_turtlebot_cut.mcap"

# fuzz_datasets: EuRoC V1_01 and KITTI 07, their text files cut to their first lines.
E=$D/euroc_v101
first_image=$(sed -n '2p' "$E/mav0/cam0/data.csv" | cut -d, -f2 | tr -d '\r')
printf '%s\n' "$first_image" >"$TMP/images"
pack "$OUT/fuzz_datasets/euroc" 00 "$E/mav0/cam0/sensor.yaml" "$(cut_lines "$E/mav0/cam0/data.csv" 12 cam0.csv)" \
  "$(cut_lines "$E/mav0/imu0/data.csv" 40 imu.csv)" "$(cut_lines "$E/groundtruth_tum.txt" 12 gt.tum)" "$TMP/images" \
  "$E/mav0/cam1/sensor.yaml"
pack "$OUT/fuzz_datasets/euroc_mono" 00 "$E/mav0/cam0/sensor.yaml" "$TMP/cam0.csv" "$TMP/imu.csv" "$TMP/gt.tum"
K=$D/kitti07
pack "$OUT/fuzz_datasets/kitti" 01 "$K/calib.txt" "$(cut_lines "$K/times.txt" 12 times.txt)" \
  "$(cut_lines "$K/poses.txt" 12 poses.txt)"
pack "$OUT/fuzz_datasets/kitti_stereo" 03 "$K/calib.txt" "$TMP/times.txt" "$TMP/poses.txt"
pack "$OUT/fuzz_datasets/kitti_no_poses" 01 "$K/calib.txt" "$TMP/times.txt"

# fuzz_trajectory: the TUM, KITTI and times files of the shared sets.
pack "$OUT/fuzz_trajectory/euroc_gt.tum" 00 "$TMP/gt.tum"
pack "$OUT/fuzz_trajectory/kitti00_gt.kitti" 01 "$(cut_lines "$D/trajectories/KITTI_00_gt.txt" 20 kitti00_gt)"
pack "$OUT/fuzz_trajectory/kitti00_orb.kitti" 01 "$(cut_lines "$D/trajectories/KITTI_00_ORB.txt" 20 kitti00_orb)"
pack "$OUT/fuzz_trajectory/kitti07.times" 02 "$TMP/times.txt"
pack "$OUT/fuzz_trajectory/kitti07_with_times" 03 "$TMP/poses.txt" "$TMP/times.txt"

count=$(find "$OUT" -type f | wc -l)
echo "seed_corpus.sh: $count seeds in $OUT" >&2
