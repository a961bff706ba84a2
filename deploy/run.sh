#!/usr/bin/env bash
# Installs, builds and runs Perennial's main job on its embedded defaults, on the shared real data:
# the pipeline from real recordings to the service mesh:
#   1. EuRoC V1_01 and KITTI 07 imported into recordings (MCAP: omgidl schemas, CDR messages),
#   2. each recording described (`perennial mcap info`),
#   3. the reference absolute pose error of the shared KITTI 00 trajectories reproduced,
#   4. the localization pipeline on the simulator's quick scenario: a map from the midday sortie,
#      then an afternoon sortie (covered) and a night sortie (not covered) localized against it
#      with appearance-based landmark selection, Omega(f_rank, 0.2),
#   5. the service mesh on loopback (perennial launch deploy/mesh/loopback.yaml) and one vehicle,
#      car-1, driving the quick scenario's six sorties in time order: each is localized online
#      through the mesh (perennial play --step) against the map the sorties before it grew, then
#      uploaded and ingested (rich or observation session, summarization back to a budget after a
#      rich one); the second night localizes against landmarks the first night made. One line per
#      sortie (localized, RMS, downlink, latency, session kind, map size), mesh_report.json and
#      mesh.png.
# Results go to build/main/ (PERENNIAL_OUT overrides); the data folder is PERENNIAL_DATA_DIR
# (default ../shared/data).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/deploy/build.sh"

DATA=${PERENNIAL_DATA_DIR:-$ROOT/../shared/data}
OUT=${PERENNIAL_OUT:-$ROOT/build/main}
BIN=$ROOT/build/bin/perennial
if [[ ! -d $DATA ]]; then
  echo "run: the shared data folder $DATA is absent; set PERENNIAL_DATA_DIR" >&2
  exit 1
fi
mkdir -p "$OUT"

step() { echo; echo "== $*" >&2; }
step "import EuRoC V1_01 (cam0, cam1, IMU, ground truth)"
"$BIN" dataset import euroc "$DATA/euroc_v101" --out "$OUT/euroc_v101.mcap" | tee "$OUT/euroc_v101.import.json"
"$BIN" mcap info "$OUT/euroc_v101.mcap" | tee "$OUT/euroc_v101.info.json"
step "import KITTI 07 (image_0, calibration, ground truth)"
"$BIN" dataset import kitti "$DATA/kitti07" --out "$OUT/kitti07.mcap" | tee "$OUT/kitti07.import.json"
"$BIN" mcap info "$OUT/kitti07.mcap" | tee "$OUT/kitti07.info.json"
step "a real ROS 2 recording, read by the same reader"
"$BIN" mcap info "$DATA/mcap/nav2_turtlebot.mcap" | tee "$OUT/nav2_turtlebot.info.json"
step "absolute pose error of ORB-SLAM2 on KITTI 00 (SE(3) alignment), as the reference evo result"
"$BIN" traj ape "$DATA/trajectories/KITTI_00_gt.txt" "$DATA/trajectories/KITTI_00_ORB.txt" --align se3 \
  | tee "$OUT/kitti00_ape_se3.json"
step "simulate the quick scenario (6 traversals, midday to night), build a midday map, localize"
rm -rf "$OUT/quick" "$OUT/quick_map.db"
"$BIN" simulate --scenario quick --seed 1 --out "$OUT/quick" > "$OUT/quick.simulate.json"
"$BIN" map build --sortie "$OUT"/quick/sortie_00_*.mcap --poses ground-truth --frames ::2 \
  --out "$OUT/quick_map.db" | tee "$OUT/quick_map.build.json"
for sortie in "$OUT"/quick/sortie_01_*.mcap "$OUT"/quick/sortie_04_*.mcap; do
  echo "-- $(basename "$sortie")" >&2
  "$BIN" localize --map "$OUT/quick_map.db" --sortie "$sortie" --ranking frank --sr 0.2 --reference \
    --out "$OUT/$(basename "$sortie" .mcap).localize.json" | tee "$OUT/$(basename "$sortie" .mcap).summary.json"
done
step "the mesh on loopback (deploy/mesh/loopback.yaml): one vehicle, car-1, drives the quick scenario's six sorties in time order; each is localized online (perennial play --step) against the map of the sorties before it, then uploaded and ingested (perennial upload; budget 12000: the first session has 11,110 landmarks)"
export PERENNIAL_DDS_TAG="perennial-main-$$"   # this run's mesh only
rm -rf "$OUT/mesh_map.db" "$OUT/mesh_spool"
"$BIN" launch "$ROOT/deploy/mesh/loopback.yaml" --map "$OUT/mesh_map.db" --set ingest.budget=12000 \
  --set ingest.spool="$OUT/mesh_spool" \
  > "$OUT/mesh_launch.jsonl" 2> "$OUT/mesh_launch.log" &
LAUNCH_PID=$!
trap 'kill -INT $LAUNCH_PID 2>/dev/null; wait $LAUNCH_PID 2>/dev/null' EXIT
"$BIN" status --wait 60 --launch "$ROOT/deploy/mesh/loopback.yaml" > "$OUT/mesh_status.json"
NAMES=()
for sortie in "$OUT"/quick/sortie_*.mcap; do
  name=$(basename "$sortie" .mcap)
  rm -f "$OUT/$name.play.json" "$OUT/$name.play.summary.json"
  if (( ${#NAMES[@]} > 0 )); then   # the first sortie has no map to localize against
    "$BIN" play --sortie "$sortie" --vehicle car-1 --step --quiet --out "$OUT/$name.play.json" \
      > "$OUT/$name.play.summary.json"
  fi
  "$BIN" upload --sortie "$sortie" --vehicle car-1 --quiet > "$OUT/$name.upload.json"
  NAMES+=("$name")
  "${PYTHON:-/usr/bin/python3}" "$ROOT/deploy/main_report.py" line "$OUT" "$name"
done
"$BIN" status > "$OUT/mesh_status_after.json"
kill -INT $LAUNCH_PID
wait $LAUNCH_PID || true
trap - EXIT
"$BIN" map info "$OUT/mesh_map.db" > "$OUT/mesh_map.info.json"
"${PYTHON:-/usr/bin/python3}" "$ROOT/deploy/main_report.py" report "$OUT" "${NAMES[@]}"
echo >&2
echo "run: results in $OUT" >&2
