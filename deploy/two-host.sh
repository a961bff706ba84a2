#!/usr/bin/env bash
# The two-host deployment on one machine: the cloud services (deploy/mesh/cloud.yaml) and one
# vehicle (deploy/mesh/vehicle.yaml) in two network namespaces joined by a veth pair, the downlink
# shaped to 1 Mbit/s and the uplink to 256 kbit/s with `tc ... tbf`, Cyclone DDS on unicast peers
# across the pair (deploy/cyclonedds/vehicle.xml, cloud.xml; multicast off). A simulated City
# sortie (the quick scenario's sortie 01, against a map of sortie 00) is played through it one
# frame at a time and compared with `perennial localize` of the same sortie and map on this host.
#
#   sudo deploy/two-host.sh [--out DIR] [--json FILE] [--down RATE] [--up RATE] [--rate R] [--keep]
#
# --rate R plays the sortie at R times its clock (12.5 Hz at 1) instead of one frame at a time:
# then the link's delays meet the pose solver's timeouts, and frames may be solved on the cache.
#
# Needs root (ip netns, tc) and a built tree (deploy/build.sh). It prints progress on stderr and a
# JSON report on stdout (and to --json FILE): the frames each run localized, their RMS, the bytes
# the link carried during discovery and during the sortie in each direction, the shaper's drops.
# Traffic stays on the pair: the addresses below exist only inside the two namespaces this script
# creates, and it deletes them (and stops what it started) on exit, unless --keep.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BIN=${PERENNIAL_BIN_DIR:-$ROOT/build/bin}/perennial
PY=${PYTHON:-/usr/bin/python3}
OUT=$ROOT/build/two-host
JSON=""
DOWN=1mbit
UP=256kbit
KEEP=0
MODE=(--step)
while (( $# )); do
  case $1 in
    --out) OUT=$2; shift 2 ;;
    --json) JSON=$2; shift 2 ;;
    --down) DOWN=$2; shift 2 ;;
    --up) UP=$2; shift 2 ;;
    --rate) MODE=(--rate "$2"); shift 2 ;;
    --keep) KEEP=1; shift ;;
    *) echo "two-host: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
if [[ $(id -u) != 0 ]]; then
  echo "two-host: needs root (it creates network namespaces and shapes them with tc)" >&2
  exit 77
fi
for tool in ip tc; do
  command -v $tool > /dev/null || { echo "two-host: '$tool' is missing (Debian package iproute2)" >&2; exit 1; }
done
[[ -x $BIN ]] || { echo "two-host: $BIN is missing (run deploy/build.sh)" >&2; exit 1; }

step() { echo "== two-host: $*" >&2; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

# The data: the quick scenario's first two sorties (City, midday), the map of the first.
step "simulate the quick scenario (seed 1), map of sortie 00, reference localization of sortie 01"
if [[ ! -f $OUT/map.db ]]; then
  rm -rf "$OUT/quick"
  "$BIN" simulate --scenario quick --seed 1 --quiet --out "$OUT/quick" > "$OUT/simulate.json"
  "$BIN" map build --sortie "$OUT"/quick/sortie_00_*.mcap --poses ground-truth --frames ::2 \
    --out "$OUT/map.db.tmp" > "$OUT/map_build.json"
  mv "$OUT/map.db.tmp" "$OUT/map.db"
fi
SORTIE=$(ls "$OUT"/quick/sortie_01_*.mcap)
# The reference selects as the cloud's selector does (cloud.yaml's max_landmarks, 0: no cap).
CAP=$(sed -n 's/.*max_landmarks: *\([0-9]*\).*/\1/p' "$ROOT/deploy/mesh/cloud.yaml" | head -1)
"$BIN" localize --map "$OUT/map.db" --sortie "$SORTIE" --ranking frank --sr 0.2 --max-landmarks "${CAP:-0}" --quiet \
  --out "$OUT/localize.json" > "$OUT/localize.summary.json"

# The two hosts.
ID=$$
NS_C=pn2h-cloud-$ID
NS_V=pn2h-vehicle-$ID
IF_C=pn2hc$ID
IF_V=pn2hv$ID
ADDR_C=10.213.77.1
ADDR_V=10.213.77.2
PIDS=()
cleanup() {
  local code=$?
  for pid in "${PIDS[@]}"; do kill -INT "$pid" 2> /dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2> /dev/null || true; done
  if (( ! KEEP )); then
    ip netns del "$NS_C" 2> /dev/null || true
    ip netns del "$NS_V" 2> /dev/null || true
  fi
  exit $code
}
trap cleanup EXIT
trap 'exit 130' INT TERM

step "namespaces $NS_C and $NS_V, veth $IF_C <-> $IF_V; downlink $DOWN, uplink $UP (tbf)"
ip netns add "$NS_C"
ip netns add "$NS_V"
ip link add "$IF_C" type veth peer name "$IF_V"
ip link set "$IF_C" netns "$NS_C"
ip link set "$IF_V" netns "$NS_V"
ip -n "$NS_C" addr add $ADDR_C/30 dev "$IF_C"
ip -n "$NS_V" addr add $ADDR_V/30 dev "$IF_V"
for ns in "$NS_C" "$NS_V"; do ip -n "$ns" link set lo up; done
ip -n "$NS_C" link set "$IF_C" up
ip -n "$NS_V" link set "$IF_V" up
# The shaper queues what exceeds the rate for up to `latency` before it drops: a cellular modem's
# buffer holds about a second of traffic, and a queue shorter than one cache update (~80 kB for a
# cold cache) would drop every first selection in part.
ip netns exec "$NS_C" tc qdisc add dev "$IF_C" root tbf rate "$DOWN" burst 16kb latency 1s
ip netns exec "$NS_V" tc qdisc add dev "$IF_V" root tbf rate "$UP" burst 8kb latency 1s

# Counters of the cloud's end: what it sends is the downlink, what it receives the uplink.
counters() {
  ip -n "$NS_C" -s -j link show dev "$IF_C" | "$PY" -c '
import json, sys
s = json.load(sys.stdin)[0]["stats64"]
print(s["tx"]["bytes"], s["rx"]["bytes"])'
}
shaper() {  # what each tbf passed and dropped: downlink bytes, drops; uplink bytes, drops
  local q='import json,sys; q=json.load(sys.stdin)[0]; print(q["bytes"], q["drops"])'
  echo "$(ip netns exec "$NS_C" tc -s -j qdisc show dev "$IF_C" | "$PY" -c "$q")" \
       "$(ip netns exec "$NS_V" tc -s -j qdisc show dev "$IF_V" | "$PY" -c "$q")"
}

TAG=perennial-two-host-$ID
export PERENNIAL_DDS_TAG=$TAG
cp "$OUT/map.db" "$OUT/cloud_map.db"
rm -rf "$OUT/cloud_run" "$OUT/vehicle_run" "$OUT/spool"
T0=$(date +%s.%N)
step "launch the cloud (map store, landmark selector, ingest, summarizer) and the vehicle car-1"
ip netns exec "$NS_C" env PERENNIAL_DDS_INTERFACE="$IF_C" PERENNIAL_VEHICLE_PEER=$ADDR_V \
  "$BIN" launch "$ROOT/deploy/mesh/cloud.yaml" --map "$OUT/cloud_map.db" --set ingest.spool="$OUT/spool" \
  --run-dir "$OUT/cloud_run" > "$OUT/cloud_launch.jsonl" 2> "$OUT/cloud_launch.log" &
PIDS+=($!)
ip netns exec "$NS_V" env PERENNIAL_DDS_INTERFACE="$IF_V" PERENNIAL_CLOUD_PEER=$ADDR_C \
  "$BIN" launch "$ROOT/deploy/mesh/vehicle.yaml" --run-dir "$OUT/vehicle_run" \
  > "$OUT/vehicle_launch.jsonl" 2> "$OUT/vehicle_launch.log" &
PIDS+=($!)

# Discovery: the services of both hosts announce themselves and their endpoints to every
# participant across the link (unicast: one copy per remote participant). It is done when the
# link falls quiet: less than IDLE_BYTES in the two directions together over 2 s (the services' periodic
# statuses and Cyclone's lease renewals are a few hundred bytes a second).
IDLE_BYTES=4000
step "discovery across the link (done when it carries < $IDLE_BYTES bytes in 2 s)"
read -r D0 U0 < <(counters)
while :; do
  sleep 2
  read -r D1 U1 < <(counters)
  NOW=$(date +%s.%N)
  if "$PY" -c "import sys; sys.exit(0 if $NOW - $T0 > 4 and ($D1 - $D0) + ($U1 - $U0) < $IDLE_BYTES else 1)"; then break; fi
  if "$PY" -c "import sys; sys.exit(0 if $NOW - $T0 > 300 else 1)"; then
    echo "two-host: the link did not fall quiet within 300 s" >&2; exit 1
  fi
  D0=$D1; U0=$U1
done
READY=$NOW
read -r DISC_DOWN DISC_UP < <(counters)
read -r DISC_TBF_DOWN DISC_DROP_DOWN DISC_TBF_UP DISC_DROP_UP < <(shaper)
step "discovery quiet after $("$PY" -c "print(round($READY - $T0, 1))") s: $DISC_DOWN bytes down, $DISC_UP up"

step "play sortie 01 on car-1 across the link (${MODE[*]})"
ip netns exec "$NS_V" env PERENNIAL_DDS_INTERFACE="$IF_V" PERENNIAL_CLOUD_PEER=$ADDR_C \
  "$BIN" play --dds vehicle --sortie "$SORTIE" --vehicle car-1 "${MODE[@]}" --no-downlink-tap --wait 180 \
  --ranking frank --sr 0.2 --out "$OUT/play.json" > "$OUT/play.summary.json" 2> "$OUT/play.log" \
  || { cat "$OUT/play.log" >&2; echo "two-host: play failed" >&2; exit 1; }
T1=$(date +%s.%N)
read -r END_DOWN END_UP < <(counters)
read -r TBF_DOWN DROP_DOWN TBF_UP DROP_UP < <(shaper)

REPORT=$("$PY" - "$OUT" "$T0" "$READY" "$T1" "$DISC_DOWN" "$DISC_UP" "$END_DOWN" "$END_UP" "$DROP_DOWN" "$DROP_UP" \
  "$DOWN" "$UP" "$DISC_DROP_DOWN" "$DISC_DROP_UP" "$DISC_TBF_DOWN" "$DISC_TBF_UP" "$TBF_DOWN" "$TBF_UP" <<'EOF'
import json, sys
out, t0, ready, t1 = sys.argv[1], *map(float, sys.argv[2:5])
disc_down, disc_up, end_down, end_up, drop_down, drop_up = map(int, sys.argv[5:11])
down_rate, up_rate = sys.argv[11:13]
disc_drop_down, disc_drop_up, disc_tbf_down, disc_tbf_up, tbf_down, tbf_up = map(int, sys.argv[13:19])
play = json.load(open(out + "/play.summary.json"))
ref = json.load(open(out + "/localize.summary.json"))
def frames(path):
    return {r["frame"] for r in json.load(open(path))["records"] if r["localized"]}
linked, loop = frames(out + "/play.json"), frames(out + "/localize.json")
solver = play.get("pose_solver", {})
print(json.dumps({
    "link": {"downlink": down_rate, "uplink": up_rate},
    "discovery": {"seconds": ready - t0, "downlink_bytes": disc_down, "uplink_bytes": disc_up},
    "play_mesh_wait_s": play.get("mesh_wait_s"),
    "sortie": {"seconds": t1 - ready, "downlink_bytes": end_down - disc_down, "uplink_bytes": end_up - disc_up,
               "cache_update_payload_bytes": play.get("downlink_bytes"),
               "request_payload_bytes": solver.get("uplink_payload_bytes")},
    "shaper_bytes": {"discovery": {"downlink": disc_tbf_down, "uplink": disc_tbf_up},
                     "sortie": {"downlink": tbf_down - disc_tbf_down, "uplink": tbf_up - disc_tbf_up}},
    "shaper_drops": {"discovery": {"downlink": disc_drop_down, "uplink": disc_drop_up},
                     "sortie": {"downlink": drop_down - disc_drop_down, "uplink": drop_up - disc_drop_up}},
    "two_host": {"mode": play.get("mode"), "frames": play["frames"], "localized": play["localized"],
                 "false_localized": play.get("false_localized"), "rms_m": play.get("rms_gt_m"),
                 "latency_ms": play.get("latency_ms"), "answered_from_cache": solver.get("answered_from_cache"),
                 "abandoned": solver.get("abandoned")},
    "loopback": {"frames": ref["iterations"], "localized": ref["localized"], "rms_m": ref.get("rms_gt_m")},
    "localized_on_loopback_not_across": sorted(loop - linked),
}, indent=1))
EOF
)
echo "$REPORT"
[[ -z $JSON ]] || echo "$REPORT" > "$JSON"
