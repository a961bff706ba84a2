#!/usr/bin/env bash
# Installs, builds and runs Perennial's main job on its embedded defaults, on the shared real data:
# the pipeline from real recordings to the service mesh:
#   1. EuRoC V1_01 and KITTI 07 imported into recordings (MCAP: omgidl schemas, CDR messages),
#   2. each recording described (`perennial mcap info`),
#   3. the reference absolute pose error of the shared KITTI 00 trajectories reproduced,
#   4. the localization pipeline on the simulator's quick scenario: a map from the midday sortie,
#      then an afternoon sortie (covered) and a night sortie (not covered) localized against it
#      with appearance-based landmark selection, Omega(f_rank, 0.2),
#   5. the map update on the same scenario: every sortie ingested in time order (rich or
#      observation session, summarization to a budget after a rich one), then the night sortie
#      localized again against the grown map,
#   6. the service mesh on loopback (perennial launch deploy/mesh/loopback.yaml) on the grown map:
#      the afternoon and the night sortie played through it as the vehicle car-1 (perennial play
#      --step), one line per sortie (localized, RMS, downlink, latency) and a plot (mesh.png).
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
step "simulate the quick scenario (5 traversals, midday to night), build a midday map, localize"
rm -rf "$OUT/quick" "$OUT/quick_map.db"
"$BIN" simulate --scenario quick --seed 1 --out "$OUT/quick" > "$OUT/quick.simulate.json"
"$BIN" map build --sortie "$OUT"/quick/sortie_00_*.mcap --poses ground-truth --frames ::2 \
  --out "$OUT/quick_map.db" | tee "$OUT/quick_map.build.json"
for sortie in "$OUT"/quick/sortie_01_*.mcap "$OUT"/quick/sortie_04_*.mcap; do
  echo "-- $(basename "$sortie")" >&2
  "$BIN" localize --map "$OUT/quick_map.db" --sortie "$sortie" --ranking frank --sr 0.2 --reference \
    --out "$OUT/$(basename "$sortie" .mcap).localize.json" | tee "$OUT/$(basename "$sortie" .mcap).summary.json"
done
step "grow a map from the quick scenario's sorties in time order (perennial ingest, budget 9000: the first session has 8,859 landmarks, the night adds its own)"
rm -f "$OUT/quick_grown.db"
for sortie in "$OUT"/quick/sortie_*.mcap; do
  echo "-- $(basename "$sortie")" >&2
  "$BIN" ingest --map "$OUT/quick_grown.db" --sortie "$sortie" --budget 9000 \
    | tee "$OUT/$(basename "$sortie" .mcap).ingest.json"
done
"$BIN" map info "$OUT/quick_grown.db" > "$OUT/quick_grown.info.json"
for sortie in "$OUT"/quick/sortie_04_*.mcap; do
  echo "-- $(basename "$sortie") against the grown map" >&2
  "$BIN" localize --map "$OUT/quick_grown.db" --sortie "$sortie" --ranking frank --sr 0.2 --reference \
    | tee "$OUT/$(basename "$sortie" .mcap).grown.summary.json"
done

step "the mesh on loopback (deploy/mesh/loopback.yaml) on the grown map: the afternoon and the night sortie localized online, one frame at a time (perennial play --step)"
export PERENNIAL_DDS_TAG="perennial-main-$$"   # this run's mesh only
cp "$OUT/quick_grown.db" "$OUT/mesh_map.db"
"$BIN" launch "$ROOT/deploy/mesh/loopback.yaml" --map "$OUT/mesh_map.db" > "$OUT/mesh_launch.jsonl" 2> "$OUT/mesh_launch.log" &
LAUNCH_PID=$!
trap 'kill -INT $LAUNCH_PID 2>/dev/null; wait $LAUNCH_PID 2>/dev/null' EXIT
"$BIN" status --wait 60 --launch "$ROOT/deploy/mesh/loopback.yaml" > "$OUT/mesh_status.json"
MESH_RUNS=()
for sortie in "$OUT"/quick/sortie_01_*.mcap "$OUT"/quick/sortie_04_*.mcap; do
  name=$(basename "$sortie" .mcap)
  "$BIN" play --sortie "$sortie" --vehicle car-1 --step --quiet --out "$OUT/$name.play.json" > "$OUT/$name.play.summary.json"
  MESH_RUNS+=("$OUT/$name.play.json")
  "${PYTHON:-/usr/bin/python3}" - "$OUT/$name.play.summary.json" "$name" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
rms = d["rms_gt_m"]
print("mesh %-32s localized %3d/%3d  rms_gt %s  downlink %.1f kB/s (%.1f kB/iteration)  latency p50 %.1f ms p99 %.1f ms"
      % (sys.argv[2], d["localized"], d["iterations"], "%.4f m" % rms if rms is not None else "n/a",
         d["downlink_bytes_per_s"] / 1e3, d["downlink_bytes_per_iteration"] / 1e3,
         d["latency_ms"]["p50"], d["latency_ms"]["p99"]), file=sys.stderr)
PY
done
"$BIN" status > "$OUT/mesh_status_after.json"
kill -INT $LAUNCH_PID
wait $LAUNCH_PID || true
trap - EXIT
"${PYTHON:-/usr/bin/python3}" "$ROOT/bench/mesh/plot_mesh.py" "$OUT/mesh.png" "${MESH_RUNS[@]}"
echo >&2
echo "run: results in $OUT" >&2
