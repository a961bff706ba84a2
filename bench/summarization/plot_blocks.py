#!/usr/bin/python3
"""Gap and wall time of CBC on spatial blocks against the block size (bench/summarization/README.md).

Reads the JSON of bench_summarization runs named sweep_b300_350k_bc<COLUMNS>_gap<G>.json in
results/ (one per block size and mip_gap) and b300_350k.json (the monolithic CBC of the same
instance), and writes images/blocks_sweep.png.
"""
import glob
import json
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")


def load(gap, n):
    """(block columns, wall s, CPU s, gap %) of the runs that decomposed (more than 3 blocks' worth
    of landmarks, SummarizerOptions::block_columns)."""
    rows = []
    for path in glob.glob(os.path.join(RESULTS, f"sweep_b300_350k_bc*_gap{gap}.json")):
        columns = int(re.search(r"_bc(\d+)_", path).group(1))
        if 3 * columns >= n:
            continue
        with open(path) as f:
            blocks = json.load(f)["blocks"]
        rows.append((columns, blocks["seconds"], blocks["cpu_seconds"], 100 * blocks["gap"]))
    return sorted(rows)


def main():
    with open(os.path.join(RESULTS, "b300_350k.json")) as f:
        doc = json.load(f)
    mono = doc["cbc"]
    n = doc["instance"]["landmarks"]
    fig, (ax_gap, ax_time) = plt.subplots(1, 2, figsize=(11, 4.2))
    for gap, style in (("1e-4", "o-"), ("1e-3", "s--")):
        rows = load(gap, n)
        if not rows:
            continue
        x = [r[0] / 1000 for r in rows]
        ax_gap.plot(x, [r[3] for r in rows], style, label=f"blocks, mip_gap {gap}")
        ax_time.plot(x, [r[1] for r in rows], style, label=f"blocks wall, mip_gap {gap}")
        ax_time.plot(x, [r[2] for r in rows], style, alpha=0.4, label=f"blocks CPU, mip_gap {gap}")
    for ax in (ax_gap, ax_time):
        ax.axvline(n / 1000, color="grey", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("landmarks per block (thousands; grey: the whole instance)")
    ax_gap.axhline(100 * mono["gap"], color="k", lw=1, label="monolithic CBC (LP rounding)")
    ax_gap.axhline(0.1, color="r", lw=0.8, ls=":", label="target 0.1 %")
    ax_gap.set_yscale("log")
    ax_gap.set_ylabel("gap to own lower bound (%)")
    ax_gap.legend(fontsize=8)
    ax_time.axhline(mono["seconds"], color="k", lw=1, label="monolithic CBC wall")
    ax_time.axhline(30, color="r", lw=0.8, ls=":", label="limit 30 s")
    ax_time.set_ylabel("seconds")
    ax_time.legend(fontsize=8)
    fig.suptitle("350k -> 150k landmarks, b = 300: CBC on spatial blocks, 30 s limit")
    fig.tight_layout()
    os.makedirs(os.path.join(HERE, "images"), exist_ok=True)
    fig.savefig(os.path.join(HERE, "images", "blocks_sweep.png"), dpi=110)


if __name__ == "__main__":
    main()
