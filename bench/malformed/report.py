#!/usr/bin/env python3
"""bench/malformed/run.sh's sampler and report.
    report.py sample STATUS.json RSS.csv   every 10 s, the VmRSS of each service of STATUS.json
    report.py report OUT REPLAY_STATUS     OUT/malformed.json and OUT/rss.png; exit 1 on a failure"""
import csv
import glob
import json
import os
import sys
import time

PERIOD_S = 10
# VmRSS is bounded when the second half of the run holds no more than the first half's peak plus
# 5 % and 2 MB: a leak grows with the samples taken (~100 per second here), so it shows as a
# second half above the first, while the allocator's caches and the services' own buffers (the
# selector's map replica, the cache of a vehicle) are filled in the first minutes and stay.
GROWTH_FRACTION = 0.05
GROWTH_KB = 2048


def services(status_path):
    with open(status_path) as f:
        return [(s["name"], s["pid"]) for s in json.load(f)["services"]]


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return -1
    return -1


def sample(status_path, out_csv):
    procs = services(status_path)
    start = time.monotonic()
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "service", "pid", "rss_kb"])
        while True:
            t = round(time.monotonic() - start, 1)
            for name, pid in procs:
                w.writerow([t, name, pid, rss_kb(pid)])
            f.flush()
            time.sleep(PERIOD_S)


def report(out, replay_status):
    start = {s["name"]: s for s in json.load(open(os.path.join(out, "status_start.json")))["services"]}
    end = {s["name"]: s for s in json.load(open(os.path.join(out, "status_end.json")))["services"]}
    stream = json.load(open(os.path.join(out, "stream.json")))
    problems = []
    # No crash: a service that died was restarted by launch under a new pid, or is gone.
    restarted = sorted(n for n in start if n not in end or end[n]["pid"] != start[n]["pid"])
    for n in restarted:
        problems.append(f"{n} died (pid {start[n]['pid']} -> {end.get(n, {}).get('pid', 'gone')})")
    # No missed valid sample: every play equals the reference, pose for pose.
    reference = open(os.path.join(out, "reference.tum")).read()
    plays = sorted(glob.glob(os.path.join(out, "play_*.tum")), key=lambda p: int(p.rsplit("_", 1)[1][:-4]))
    equal = sum(1 for p in plays if open(p).read() == reference)
    if not plays:
        problems.append("no play ran during the stream")
    if equal != len(plays):
        problems.append(f"{len(plays) - equal} of {len(plays)} plays differ from the reference")
    # VmRSS.
    rows = list(csv.DictReader(open(os.path.join(out, "rss.csv"))))
    rss = {}
    for r in rows:
        rss.setdefault(r["service"], []).append((float(r["t_s"]), int(r["rss_kb"])))
    memory = {}
    for name, series in rss.items():
        alive = [(t, kb) for t, kb in series if kb >= 0]
        if len(alive) < 4:
            continue
        half = len(alive) // 2
        first = max(kb for _, kb in alive[:half])
        second = max(kb for _, kb in alive[half:])
        bounded = second <= first * (1 + GROWTH_FRACTION) + GROWTH_KB
        memory[name] = {"first_kb": alive[0][1], "first_half_max_kb": first, "second_half_max_kb": second,
                        "last_kb": alive[-1][1], "samples": len(alive), "bounded": bounded}
        if not bounded:
            problems.append(f"{name}: VmRSS grew from {first} kB (first half's peak) to {second} kB")
    rejected = {n: end[n]["samples_rejected"] - start[n]["samples_rejected"] for n in end if n in start}
    # What a valid sample lost on the way would show: Cyclone's own drops per service (transit,
    # resource limits), and gaps in the odometry increments (a keep-last history that overwrote
    # an increment before the take counts nowhere else).
    def detail_delta(key):
        out = {}
        for n in end:
            if n in start:
                d = end[n].get("detail") or {}
                d0 = start[n].get("detail") or {}
                if key in d:
                    out[n] = d[key] - d0.get(key, 0)
        return out
    dropped = {"dds_lost": detail_delta("dds_lost"), "dds_rejected": detail_delta("dds_rejected"),
               "odometry_gaps": {**detail_delta("gaps"), **detail_delta("odometry_gaps")}}
    # Each play against the reference: the first pose that differs, and the pose solver's
    # counters the play reported at its end (cumulative: the difference to the play before).
    ref_lines = reference.splitlines()
    per_play = []
    previous = {}
    for p in plays:
        lines = open(p).read().splitlines()
        first = next((i for i, (a, b) in enumerate(zip(lines, ref_lines)) if a != b),
                     None if len(lines) == len(ref_lines) else min(len(lines), len(ref_lines)))
        try:
            ps = json.load(open(p[:-4] + ".json")).get("pose_solver", {})
        except (OSError, ValueError):
            ps = {}
        # Well-formed samples the pose solver refused (kinds without "(malformed)"): a valid one
        # refused would show here.
        ps["refused_well_formed"] = sum(n for k, n in ps.get("rejected", {}).items() if "(malformed)" not in k)
        counts = {k: ps.get(k, 0) - previous.get(k, 0) for k in
                  ("odometry_gaps", "answered_from_cache", "abandoned", "frames_dropped", "begun_without_odometry",
                   "refused_well_formed")}
        previous = {k: ps.get(k, 0) for k in counts}
        per_play.append({"play": p.rsplit("_", 1)[1][:-4], "first_difference": first, **counts})
    if int(replay_status) != 0:
        problems.append(f"perennial replay exited {replay_status}")
    result = {"minutes": stream["minutes"], "malformed_published": stream["written"],
              "by_topic": stream["by_topic"], "corpus_files": stream["corpus_files"],
              "rejected_by_service": rejected, "restarted": restarted,
              "plays": len(plays), "plays_equal": equal, "dropped": dropped,
              "differing_plays": [q for q in per_play if q["first_difference"] is not None],
              "plays_with_odometry_gaps": sum(1 for q in per_play if q["odometry_gaps"] > 0), "memory": memory, "problems": problems}
    with open(os.path.join(out, "malformed.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result, indent=1))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(9, 4.8))
        for name, series in sorted(rss.items()):
            ax.plot([t / 60 for t, _ in series], [kb / 1024 for _, kb in series], label=name)
        ax.set_xlabel("minutes into the malformed stream")
        ax.set_ylabel("VmRSS (MiB)")
        ax.set_title(f"{stream['written']} malformed samples on {len(stream['by_topic'])} topics; "
                     f"{equal}/{len(plays)} plays equal to the reference", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "rss.png"), dpi=110)
    except ImportError:
        pass
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "sample":
        sample(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "report":
        sys.exit(report(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
