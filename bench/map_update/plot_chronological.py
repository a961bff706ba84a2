#!/usr/bin/env python3
"""Plots a chronological map-update run: one `perennial ingest` JSON per sortie in a folder
(named after the sortie, as bench/map_update/run_chronological.sh writes them). Upper panel: the
translation RMS of the offline localization against the map of its time, the coverage threshold,
and which sorties became rich sessions; lower panel: landmarks in the map after each step.

Usage: plot_chronological.py DIR [--threshold 0.10] [--out FILE.png]
"""
import argparse
import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir")
    parser.add_argument("--threshold", type=float, default=0.10)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    rows = []
    for path in sorted(glob.glob(os.path.join(args.dir, "sortie_*.json"))):
        with open(path) as f:
            text = f.read().strip()
        if not text:
            continue  # a step still running or failed: its .err says why
        d = json.loads(text)
        name = os.path.basename(path)[:-5]
        rows.append((name.split("_", 2)[-1][-5:].replace("-", ":"), d))
    if not rows:
        raise SystemExit(f"no ingest results in {args.dir}")
    labels = [r[0] for r in rows]
    x = range(len(rows))
    rms = [r[1].get("rms_prior_m") for r in rows]
    kinds = [r[1]["kind"] for r in rows]
    total = [r[1]["landmarks_total"] for r in rows]
    before = [(r[1].get("summarization") or {}).get("landmarks_before", t) for r, t in zip(rows, total)]
    fig, (a, b) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for i, (v, k) in enumerate(zip(rms, kinds)):
        colour = {"observation": "tab:blue", "rich": "tab:red", "first": "tab:green"}.get(k, "grey")
        a.bar(i, v if v is not None else args.threshold * 1.5, color=colour, hatch=None if v is not None else "//")
    a.axhline(args.threshold, color="k", linestyle="--", linewidth=1, label=f"threshold {args.threshold} m")
    # rms_gt, the error against the simulator's ground truth: the update never sees it, and it
    # shows what rms_prior cannot (a session placed off the true frame); values above the axis are
    # drawn at its top with their value.
    top = args.threshold * 1.6
    gt = [r[1].get("rms_gt_m") for r in rows]
    gx = [i for i, v in enumerate(gt) if v is not None]
    (gt_line,) = a.plot(gx, [min(gt[i], top * 0.97) for i in gx], "kx", label="rms_gt (not used by the update)")
    for i in gx:
        if gt[i] > top * 0.97:
            a.annotate(f"{gt[i]:.2f}", (i, top * 0.97), textcoords="offset points", xytext=(0, -10), ha="center",
                       fontsize=7)
    a.set_ylim(0, top)
    a.set_ylabel("rms_prior (m)\nagainst the map of its time")
    a.legend(handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in ("tab:green", "tab:blue", "tab:red")]
             + [a.lines[0], gt_line], labels=["first session", "observation session", "rich session (hatched: lost)",
                                               a.lines[0].get_label(), gt_line.get_label()], fontsize=8)
    b.plot(x, before, marker="x", linestyle=":", color="tab:red", label="before summarization")
    b.plot(x, total, marker="o", label="after the step")
    b.legend(fontsize=8)
    b.set_ylabel("landmarks in the map")
    b.set_xticks(list(x))
    b.set_xticklabels(labels, rotation=60, fontsize=8)
    b.set_xlabel("sortie (start time)")
    fig.suptitle(os.path.basename(os.path.normpath(args.dir)))
    fig.tight_layout()
    out = args.out or os.path.join(args.dir, "chronological.png")
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == "__main__":
    main()
