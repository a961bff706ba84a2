#!/usr/bin/env python3
"""Helpers of bench/mesh/run.sh (standard library only).

  mesh_bench.py time-localize OUT.json REPS -- PERENNIAL_ARGS...
      The same step in one process, REPS times: `perennial localize` prints the selection's time
      per iteration (selection_ms_per_iteration: candidates, ranking, Omega) and the vehicle's
      (ms_per_iteration: guided matching and the pose solve); their sum is the step.
  mesh_bench.py ddsperf PING.out SIZE OUT.json
      The round trips of a `ddsperf ping` run: one line per second; the first is dropped
      (discovery, first fragments). ddsperf prints half the round trip (ddsperf.c divides by 2),
      so the round trip is twice what it prints.
  mesh_bench.py report DIR
      DIR/mesh_bench.json from the pieces in DIR; the table on stdout.
"""
import json
import os
import re
import statistics
import subprocess
import sys
import time



def log(*args):
    print("mesh_bench:", *args, file=sys.stderr, flush=True)


def time_localize(out, reps, cmd):
    """The same step in one process: `perennial localize` times the selection (candidates,
    ranking, Omega) and the vehicle's matching and solving of each iteration separately; their sum
    is what one iteration through the mesh does, less the transport."""
    docs, per_it = [], []
    for r in range(reps):
        proc = subprocess.run(cmd + ["--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if proc.returncode != 0:
            sys.exit("mesh_bench: %s failed (%d): %s" % (" ".join(cmd), proc.returncode, proc.stderr.decode(errors="replace")))
        doc = json.loads(proc.stdout)
        if doc.get("selection_ms_per_iteration") is None:
            sys.exit("mesh_bench: perennial localize printed no selection_ms_per_iteration (an older build?)")
        per_it.append(doc["ms_per_iteration"] + doc["selection_ms_per_iteration"])
        docs.append(doc)
        log("in process, run %d/%d: %.3f ms per iteration (selection %.3f, match + solve %.3f)"
            % (r + 1, reps, per_it[-1], doc["selection_ms_per_iteration"], doc["ms_per_iteration"]))
    result = {
        "iterations": docs[0]["iterations"],
        "localized": docs[0]["localized"],
        "rms_gt_m": docs[0]["rms_gt_m"],
        "ms_per_iteration": statistics.median(per_it),
        "ms_per_iteration_runs": per_it,
        "selection_ms_per_iteration": statistics.median(d["selection_ms_per_iteration"] for d in docs),
        "match_solve_ms_per_iteration": statistics.median(d["ms_per_iteration"] for d in docs),
        "match_solve_ms_per_iteration_runs": [d["ms_per_iteration"] for d in docs],
        "localize": docs[0],
    }
    json.dump(result, open(out, "w"), indent=1)


def parse_ddsperf(path, size, out):
    pat = re.compile(r"size (\d+) mean ([0-9.]+)us min ([0-9.]+)us 50% ([0-9.]+)us 90% ([0-9.]+)us "
                     r"99% ([0-9.]+)us max ([0-9.]+)us cnt (\d+)")
    lines = []
    for line in open(path):
        m = pat.search(line)
        if m:
            v = [float(x) for x in m.groups()]
            lines.append({"size": int(v[0]), "mean": v[1], "min": v[2], "p50": v[3], "p90": v[4], "p99": v[5],
                          "max": v[6], "cnt": int(v[7])})
    if len(lines) < 2:
        sys.exit("mesh_bench: %s: fewer than two ddsperf latency lines (did ping find pong?)" % path)
    lines = lines[1:]
    med = lambda k: statistics.median(x[k] for x in lines)  # noqa: E731
    result = {
        "payload_bytes": size,
        "ddsperf_size": lines[0]["size"],
        "seconds": len(lines),
        "roundtrips": sum(x["cnt"] for x in lines),
        # Medians over the one-second lines, doubled: ddsperf prints half the round trip.
        "p50": 2 * med("p50"), "p90": 2 * med("p90"), "p99": 2 * med("p99"), "mean": 2 * med("mean"),
        "p99_worst_second": 2 * max(x["p99"] for x in lines),
        # Ping waits for its pong: a second's count is the round-trip rate, loop overhead included.
        "us_per_roundtrip_from_count": 1e6 * len(lines) / sum(x["cnt"] for x in lines),
        "printed_lines": lines,
    }
    json.dump(result, open(out, "w"), indent=1)


def percentile_block(latency):
    return {k: latency[k] for k in ("p50", "p90", "p99", "max")}


def lo_per_iteration(d, prefix, i, frames):
    c = json.load(open(os.path.join(d, "%s_%d.lo.json" % (prefix, i))))
    if c["after"]["tx_bytes"] <= c["before"]["tx_bytes"]:
        sys.exit("mesh_bench: %s_%d.lo.json: no bytes crossed loopback during the play" % (prefix, i))
    return ((c["after"]["tx_bytes"] - c["before"]["tx_bytes"]) / frames,
            (c["after"]["tx_packets"] - c["before"]["tx_packets"]) / frames)


def security_cost(d, meta, runs, open_latency):
    """The secured plays against the open ones: p50 latency, and what crossed loopback per
    iteration (lo's tx counter around each play: every datagram of the run once, frames,
    requests, selections, poses, odometry, acknowledgements, heartbeats and discovery; in a network
    namespace of the benchmark's own, nothing else)."""
    n = meta.get("secured_runs", 0)
    if n == 0:
        return None
    secured = [json.load(open(os.path.join(d, "secured_play_%d.json" % i))) for i in range(1, n + 1)]
    def side(plays, prefix, count):
        lo = [lo_per_iteration(d, prefix, i, plays[i - 1]["frames"]) for i in range(1, count + 1)]
        return {
            "p50_runs": [p["latency_ms"]["p50"] for p in plays],
            "p99_runs": [p["latency_ms"]["p99"] for p in plays],
            "lo_bytes_per_iteration_runs": [b for b, _ in lo],
            "lo_bytes_per_iteration": statistics.median(b for b, _ in lo),
            "lo_packets_per_iteration": statistics.median(p for _, p in lo),
            "downlink_bytes_per_iteration": statistics.median(p["downlink_bytes"] / p["frames"] for p in plays),
        }
    o, x = side(runs, "play", len(runs)), side(secured, "secured_play", n)
    o["p50_ms"] = open_latency["p50"]
    x["p50_ms"] = statistics.median(x["p50_runs"])
    return {
        "what": "the same mesh launched with --security (deploy/security/make-fleet.sh: authenticated, "
                "access-controlled, discovery, map and downlink encrypted), the same play --step with car-1's "
                "credentials",
        "lo_private": meta["lo_private"],
        "open": o,
        "secured": x,
        "ratio_p50": x["p50_ms"] / o["p50_ms"],
        "ratio_lo_bytes_per_iteration": x["lo_bytes_per_iteration"] / o["lo_bytes_per_iteration"],
        "same_result_as_open": all(s["localized"] == runs[0]["localized"] and s["rms_gt_m"] == runs[0]["rms_gt_m"]
                                   for s in secured),
    }


def report(d):
    meta = json.load(open(os.path.join(d, "meta.json")))
    runs, inprocs = [], []
    for i in range(1, meta["runs"] + 1):
        runs.append(json.load(open(os.path.join(d, "play_%d.json" % i))))
        inprocs.append(json.load(open(os.path.join(d, "in_process_%d.json" % i))))
    inproc = {
        "localized": inprocs[0]["localized"],
        "rms_gt_m": inprocs[0]["rms_gt_m"],
        "ms_per_iteration": statistics.median(x for p in inprocs for x in p["ms_per_iteration_runs"]),
        "ms_per_iteration_runs": [p["ms_per_iteration_runs"] for p in inprocs],
        "match_solve_ms_per_iteration": statistics.median(
            x for p in inprocs for x in p["match_solve_ms_per_iteration_runs"]),
        "match_solve_ms_per_iteration_runs": [p["match_solve_ms_per_iteration_runs"] for p in inprocs],
    }
    frames = runs[0]["frames"]
    per_run = [percentile_block(r["latency_ms"]) for r in runs]
    median_over_runs = {k: statistics.median(p[k] for p in per_run) for k in ("p50", "p90", "p99", "max")}
    dds = {name: json.load(open(os.path.join(d, "ddsperf_%s.json" % name)))
           for name in ("64B", "selection_size", "frame_size")}
    in_ms = inproc["ms_per_iteration"]
    # A play on a mesh that served a sortie before also receives the newest earlier selection
    # (transient-local: late joiners get the last sample), and counts it: such a run has more
    # selections than iterations (this sortie needs no relocalization, one selection a frame).
    clean = [r for r in runs if r["downlink_selections"] == r["frames"] + r["relocalizations"]] or runs
    down = statistics.median(r["downlink_bytes"] / r["frames"] for r in clean)
    wire = statistics.median(r["downlink_wire_bytes"] / r["frames"] for r in clean)
    solve_ms = statistics.median(r["ms_per_iteration"] for r in runs)
    # Each iteration crosses DDS four times: the frame (vehicle sensors -> pose solver), the request
    # (pose solver -> selector), the selection (back) and the estimate (pose solver -> play); two
    # of them large. One way is half a ddsperf round trip, so the transport alone costs about
    # RTT(frame)/2 + RTT(selection)/2 + RTT(64 B).
    floor_us = dds["frame_size"]["p50"] / 2 + dds["selection_size"]["p50"] / 2 + dds["64B"]["p50"]
    same = all(r["localized"] == inproc["localized"] and r["rms_gt_m"] == inproc["rms_gt_m"] for r in runs)
    result = {
        "command": meta["command"],
        "scenario": meta["scenario"],
        "sortie": meta["sortie"],
        "frames": frames,
        "in_process_ms_per_iteration": in_ms,
        "in_process": {
            "what": "wall time of the localization loop of `perennial localize --ranking frank --sr 0.2` "
                    "(LandmarkSelector::Select + PoseTracker, per iteration, files read before it), from "
                    "the arrival of its progress lines on a pseudo-terminal; median over every timing "
                    "(--reps before each play)",
            "ms_per_iteration_runs": inproc["ms_per_iteration_runs"],
            "match_solve_ms_per_iteration": inproc["match_solve_ms_per_iteration"],
            "match_solve_ms_per_iteration_runs": inproc["match_solve_ms_per_iteration_runs"],
            "localized": inproc["localized"],
            "rms_gt_m": inproc["rms_gt_m"],
        },
        "mesh_latency_ms": {"runs": per_run, "median_over_runs": median_over_runs},
        "mesh_pose_solver_match_solve_ms_per_iteration": solve_ms,
        "mesh_localized": [r["localized"] for r in runs],
        "mesh_rms_gt_m": [r["rms_gt_m"] for r in runs],
        "mesh_same_result_as_in_process": same,
        "ratio_p50": median_over_runs["p50"] / in_ms,
        # Each run's mesh p50 over the in-process time measured just before it (same load).
        "ratio_p50_runs": [p["p50"] / ip["ms_per_iteration"] for p, ip in zip(per_run, inprocs)],
        "mesh_added_ms_p50": median_over_runs["p50"] - in_ms,
        "ddsperf_rtt_us": {name: {k: dds[name][k] for k in ("payload_bytes", "p50", "p90", "p99", "mean",
                                                              "us_per_roundtrip_from_count")}
                           for name in dds},
        "transport_floor_us": floor_us,
        "downlink_bytes_per_iteration": down,
        "downlink_wire_bytes_per_iteration": wire,
        "downlink_selections": [r["downlink_selections"] for r in runs],
        "downlink_bytes_per_iteration_runs": [r["downlink_bytes_per_iteration"] for r in runs],
        "downlink_note": "from the %d of %d runs that received one selection per iteration; a play on a mesh "
                         "that served a sortie before also counts the last selection of that one "
                         "(transient-local)" % (len(clean), len(runs)),
        "feature_frame_bytes": meta["feature_frame_bytes"],
        "machine": meta["machine"],
        "plot": "none: play's --out records carry no per-frame latency (only the percentiles in latency_ms)",
    }
    secured = security_cost(d, meta, runs, median_over_runs)
    if secured is not None:
        result["security"] = secured
    json.dump(result, open(os.path.join(d, "mesh_bench.json"), "w"), indent=1)

    def row(name, value):
        print("%-58s %s" % (name, value))

    print("mesh bench: %s, %s (%d frames), %s" % (meta["scenario"], os.path.basename(meta["sortie"]), frames,
                                                   "nproc %d, load %s" % (meta["machine"]["nproc"],
                                                                          meta["machine"]["loadavg_start"])))
    row("in process, ms/iteration (select + track)", "%.3f" % in_ms)
    row("in process, ms/iteration (match + solve only)", "%.3f" % inproc["match_solve_ms_per_iteration"])
    row("in process, per run (before each play)", ", ".join("%.3f" % p["ms_per_iteration"] for p in inprocs))
    for i, p in enumerate(per_run):
        row("mesh run %d, latency ms p50 / p90 / p99 / max" % (i + 1),
            "%.3f / %.3f / %.3f / %.1f" % (p["p50"], p["p90"], p["p99"], p["max"]))
    m = median_over_runs
    row("mesh, median over runs p50 / p90 / p99", "%.3f / %.3f / %.3f" % (m["p50"], m["p90"], m["p99"]))
    row("mesh pose solver, ms/iteration (match + solve)", "%.3f" % solve_ms)
    row("ratio p50 mesh / in process (per run: its own pair)", "%.2f (runs: %s)" % (result["ratio_p50"],
                                                          ", ".join("%.2f" % x for x in result["ratio_p50_runs"])))
    row("mesh adds (p50 - in process), ms", "%.3f" % result["mesh_added_ms_p50"])
    for name in ("64B", "selection_size", "frame_size"):
        x = dds[name]
        row("ddsperf round trip, %s (%d B), us p50 / p99" % (name, x["payload_bytes"]),
            "%.1f / %.1f" % (x["p50"], x["p99"]))
    row("floor: RTT(frame)/2 + RTT(selection)/2 + RTT(64 B), us", "%.1f" % floor_us)
    row("downlink bytes / iteration (payload, wire est.)", "%.0f, %.0f" % (down, wire))
    row("same localization as in process", "yes" if same else "NO")
    if secured is not None:
        o, x = secured["open"], secured["secured"]
        row("secured mesh, latency ms p50 per run", ", ".join("%.3f" % p for p in x["p50_runs"]))
        row("p50 latency ms: open / secured / ratio", "%.3f / %.3f / %.2f" % (o["p50_ms"], x["p50_ms"],
                                                                               secured["ratio_p50"]))
        row("loopback bytes / iteration: open / secured / ratio%s" % ("" if meta["lo_private"] else " (lo shared!)"),
            "%.0f / %.0f / %.3f" % (o["lo_bytes_per_iteration"], x["lo_bytes_per_iteration"],
                                    secured["ratio_lo_bytes_per_iteration"]))
        row("loopback datagrams / iteration: open / secured", "%.1f / %.1f" % (o["lo_packets_per_iteration"],
                                                                              x["lo_packets_per_iteration"]))
        row("downlink payload bytes / iteration: open / secured", "%.0f / %.0f" % (o["downlink_bytes_per_iteration"],
                                                                                  x["downlink_bytes_per_iteration"]))
        row("secured: same localization as open", "yes" if secured["same_result_as_open"] else "NO")


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    cmd = sys.argv[1]
    if cmd == "time-localize" and len(sys.argv) > 5 and sys.argv[4] == "--":
        time_localize(sys.argv[2], int(sys.argv[3]), sys.argv[5:])
    elif cmd == "ddsperf" and len(sys.argv) == 5:
        parse_ddsperf(sys.argv[2], int(sys.argv[3]), sys.argv[4])
    elif cmd == "report" and len(sys.argv) == 3:
        report(sys.argv[2])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
