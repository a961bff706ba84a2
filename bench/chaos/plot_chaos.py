#!/usr/bin/env python3
"""Where the kills of bench_chaos fell and what they left: kills per phase of `perennial ingest`,
stacked by the state the map was found in, and the kill instants over each ingest step.
    plot_chaos.py CHAOS.json OUT.png"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PHASES = ["start (read the sortie)", "load map", "features", "localize", "build session", "adjust session", "commit session",
          "load for summary", "summarize", "commit removal"]
OUTCOMES = ["no map", "previous", "session committed, not summarized", "next", "partial", "corrupt"]
COLOURS = {"no map": "#bbbbbb", "previous": "#4c72b0", "session committed, not summarized": "#dd8452",
           "next": "#55a868", "partial": "#c44e52", "corrupt": "#000000"}


def main(path, out):
    with open(path) as f:
        run = json.load(f)
    kills = run["kill_records"]
    phases = [p for p in PHASES if any(k["phase"] == p for k in kills)]
    phases += sorted({k["phase"] for k in kills} - set(phases))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    bottom = [0] * len(phases)
    for outcome in OUTCOMES:
        counts = [sum(1 for k in kills if k["phase"] == p and k["outcome"] == outcome) for p in phases]
        if sum(counts):
            ax1.bar(phases, counts, bottom=bottom, color=COLOURS[outcome], label=outcome)
            bottom = [b + c for b, c in zip(bottom, counts)]
    ax1.set_ylabel("SIGKILLs")
    ax1.set_title(f"{run['kills']} kills in {run['runs']} runs: corrupt {run['corrupt']}, partial {run['partial']}, "
                  f"final map equal in {run['runs_final_equal']}/{run['runs']}", fontsize=9)
    ax1.tick_params(axis="x", rotation=40)
    for label in ax1.get_xticklabels():
        label.set_horizontalalignment("right")
    ax1.legend(fontsize=8)
    steps = sorted({k["step"] for k in kills})
    for outcome in OUTCOMES:
        xs = [k["after_s"] for k in kills if k["outcome"] == outcome]
        ys = [k["step"] + (k["attempt"] % 7) * 0.1 - 0.3 for k in kills if k["outcome"] == outcome]
        if xs:
            ax2.scatter(xs, ys, s=6, color=COLOURS[outcome], label=outcome)
    ax2.set_yticks(steps)
    ax2.set_yticklabels([f"sortie {s}" for s in steps])
    ax2.set_xlabel("kill instant after the ingest's start (s)")
    ax2.set_title("instants of the kills, by sortie ingested", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
