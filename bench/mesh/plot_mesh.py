#!/usr/bin/env python3
"""Plots the sorties played through the mesh by deploy/run.sh: per frame, the localization error
against the ground truth and the downlink, from the per-iteration records of `perennial play --out`.

usage: plot_mesh.py OUT.png PLAY.json [PLAY.json ...]
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, runs = sys.argv[1], sys.argv[2:]
    fig, (ax_err, ax_sel) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for path in runs:
        doc = json.load(open(path))
        name = os.path.basename(path).replace(".play.json", "")
        frames = [r["frame"] for r in doc["records"]]
        errors = [r["gt_error_m"] if r["localized"] and r["gt_error_m"] is not None else float("nan")
                  for r in doc["records"]]
        selected = [r["selected"] for r in doc["records"]]
        label = "%s: %d/%d localized, %.1f kB/iteration" % (
            name, doc["localized"], doc["iterations"], doc["downlink_bytes_per_iteration"] / 1e3)
        ax_err.plot(frames, errors, ".", markersize=3, label=label)
        ax_sel.plot(frames, selected, "-", linewidth=1, label=name)
    ax_err.set_ylabel("error vs ground truth (m)")
    ax_err.set_yscale("log")
    ax_err.legend(fontsize=8)
    ax_err.set_title("Sorties localized online through the mesh (perennial play --step)")
    ax_sel.set_ylabel("landmarks sent per iteration")
    ax_sel.set_xlabel("frame")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("plot_mesh: wrote", out, file=sys.stderr)


if __name__ == "__main__":
    main()
