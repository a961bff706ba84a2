#!/usr/bin/env python3
"""bench_fleet's rows into a table, DIR/fleet.json and a plot of the selection latency (p50, p99)
and the cloud's CPU against the vehicles.

    plot_fleet.py OUT.png LABEL=DIR [LABEL=DIR ...]

Each DIR holds one fleet_<N>.json per fleet size (bench/fleet/run.sh writes them); each becomes a
series of the plot, and DIR/fleet.json gets its rows sorted by N."""
import glob
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows_of(directory):
    rows = sorted((json.load(open(f)) for f in glob.glob(directory + "/fleet_*.json")), key=lambda r: r["vehicles"])
    json.dump(rows, open(directory + "/fleet.json", "w"), indent=1)
    return rows


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, series = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
    fig, (lat, cpu) = plt.subplots(1, 2, figsize=(11, 4))
    for label, directory in series:
        rows = rows_of(directory)
        print("%s (%s)" % (label, directory))
        print("%8s %9s %8s %8s %9s %12s" % ("vehicles", "sustained", "p50_ms", "p99_ms", "cpu_cores", "answered"))
        for r in rows:
            print("%8d %9s %8.2f %8.2f %9.2f %6d/%d" % (r["vehicles"], r["sustained"], r["p50_ms"], r["p99_ms"],
                                                     r["cpu_cores"], r["answered"], r["requests"]))
        n = [r["vehicles"] for r in rows]
        line = lat.plot(n, [r["p99_ms"] for r in rows], "s-", label=label + ": p99")[0]
        lat.plot(n, [r["p50_ms"] for r in rows], "o:", color=line.get_color(), label=label + ": p50")
        cpu.plot(n, [r["cpu_cores"] for r in rows], "^-", color=line.get_color(), label=label)
        for r in rows:
            if not r["sustained"]:
                lat.annotate("x", (r["vehicles"], r["p99_ms"]), color="red", ha="center", va="center")
    lat.axhline(20.0, color="grey", ls="--", lw=0.8, label="target: p99 20 ms at 50 vehicles")
    lat.set_xlabel("vehicles at 12.5 Hz")
    lat.set_ylabel("selection latency (ms), request to answer")
    lat.set_yscale("log")
    lat.legend(fontsize=7)
    lat.set_title("latency (red x: not sustained)")
    cpu.axhline(1.0, color="grey", ls="--", lw=0.8)
    cpu.set_xlabel("vehicles at 12.5 Hz")
    cpu.set_ylabel("cores (map store + selector, pinned to one)")
    cpu.set_ylim(0, 1.1)
    cpu.legend(fontsize=7)
    cpu.set_title("cloud CPU")
    fig.suptitle("The cloud side on one core against the fleet (bench/fleet)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("plot: " + out, file=sys.stderr)


if __name__ == "__main__":
    main()
