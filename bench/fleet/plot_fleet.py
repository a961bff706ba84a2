#!/usr/bin/env python3
"""bench/fleet/run.sh's rows (one bench_fleet JSON per fleet size) into DIR/fleet.json and the
plot DIR/fleet.png: selection latency (p50, p99) and the cloud's CPU against the vehicles."""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    out, files = sys.argv[1], sys.argv[2:]
    rows = sorted((json.load(open(f)) for f in files), key=lambda r: r["vehicles"])
    json.dump(rows, open(out + "/fleet.json", "w"), indent=1)
    print("%8s %9s %8s %8s %9s %9s" % ("vehicles", "sustained", "p50_ms", "p99_ms", "cpu_cores", "answered"))
    for r in rows:
        print("%8d %9s %8.2f %8.2f %9.2f %5d/%d" % (r["vehicles"], r["sustained"], r["p50_ms"], r["p99_ms"],
                                                 r["cpu_cores"], r["answered"], r["requests"]))
    n = [r["vehicles"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(n, [r["p50_ms"] for r in rows], "o-", label="p50 selection latency")
    ax.plot(n, [r["p99_ms"] for r in rows], "s-", label="p99 selection latency")
    ax.axhline(20.0, color="grey", ls="--", lw=0.8, label="target p99 20 ms")
    ax.set_xlabel("vehicles at 12.5 Hz")
    ax.set_ylabel("ms")
    ax.set_yscale("log")
    ax2 = ax.twinx()
    ax2.plot(n, [r["cpu_cores"] for r in rows], "^:", color="tab:red", label="cloud CPU (cores)")
    ax2.set_ylabel("cores (map store + selector)")
    ax2.set_ylim(0, 1.2)
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    ax.set_title("The cloud side on one core: selection latency and CPU against the fleet")
    fig.tight_layout()
    fig.savefig(out + "/fleet.png", dpi=120)
    print("plot: " + out + "/fleet.png", file=sys.stderr)


if __name__ == "__main__":
    main()
