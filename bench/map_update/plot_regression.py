#!/usr/bin/env python3
"""Plots the paper's regression test: for every sortie, the offline localization against the map
of its own time (the `perennial ingest` JSONs of run_chronological.sh) next to the localization
against the final map (the `perennial localize` JSONs of run_regression.sh), both with
Omega(f_0, 1.0). Upper panel: rms_prior (the paper's metric); lower panel: rms_gt (the error
against the simulator's ground truth, which rms_prior cannot see when a session's landmarks sit
off the true frame). Lost sorties are drawn as hatched bars at 1.5x the threshold; the first
session, posed by ground truth, has no bar of its own time. Prints a table; the verdict is on
rms_prior and the localized share, as the paper's.

Usage: plot_regression.py CHRONOLOGICAL_DIR REGRESSION_DIR [--threshold 0.10] [--out FILE.png]
"""
import argparse
import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(directory):
    rows = {}
    for path in sorted(glob.glob(os.path.join(directory, "sortie_*.json"))):
        with open(path) as f:
            text = f.read().strip()
        if text:
            rows[os.path.basename(path)[:-5]] = json.loads(text)
    return rows


def localized_share(d):
    if "localized_fraction" in d:
        return d["localized_fraction"]
    return d["localized"] / d["iterations"] if d.get("iterations") else 0.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("chronological")
    parser.add_argument("regression")
    parser.add_argument("--threshold", type=float, default=0.10)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    own, final = load(args.chronological), load(args.regression)
    names = [n for n in own if n in final]
    if not names:
        raise SystemExit(f"no sortie has results in both {args.chronological} and {args.regression}")
    labels = [n.split("_", 2)[-1][-5:].replace("-", ":") for n in names]
    print(f"{'sortie':8} {'kind':12} {'own rms_prior':>13} {'final':>8} {'own rms_gt':>10} {'final':>8}"
          f" {'own loc':>7} {'final':>6}  verdict")
    worse = 0
    for name, label in zip(names, labels):
        o, f = own[name], final[name]
        po, pf, go, gf = o.get("rms_prior_m"), f.get("rms_prior_m"), o.get("rms_gt_m"), f.get("rms_gt_m")
        lo, lf = localized_share(o), localized_share(f)

        def fmt(v):
            return f"{v:.4f}" if v is not None else "lost"
        # At least as well: localized as often, and an rms_prior no larger than the own-time one
        # beyond the uncertainty of an RMS estimated from N frames (relative standard error
        # 1/sqrt(2N) for Gaussian errors: 2.6 % at N = 750); a lost sortie that now localizes is
        # better; the first session has no own-time figure.
        n = max(int(round(lo * o.get("iterations", 0))), 1)
        if o["kind"] == "first":
            verdict = "first session"
        elif pf is None:
            verdict = "WORSE (lost)"
        elif po is None or (lf >= lo - 1e-9 and pf <= po * (1 + (2 * n) ** -0.5)):
            verdict = "as well or better"
        else:
            verdict = "WORSE"
        worse += verdict.startswith("WORSE")
        print(f"{label:8} {o['kind']:12} {fmt(po):>13} {fmt(pf):>8} {fmt(go):>10} {fmt(gf):>8}"
              f" {lo:7.3f} {lf:6.3f}  {verdict}")
    print(f"{worse} of {len(names)} sorties localize worse against the final map")
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    width = 0.4
    # Both panels share one scale; a bar above it is drawn at its top with its value written in.
    top = args.threshold * 1.6
    for ax, key, ylabel in ((axes[0], "rms_prior_m", "rms_prior (m)"), (axes[1], "rms_gt_m", "rms_gt (m)")):
        for i, name in enumerate(names):
            for shift, d, colour in ((-width / 2, own[name], "tab:blue"), (width / 2, final[name], "tab:orange")):
                if d is own[name] and d["kind"] == "first":
                    continue  # posed by ground truth: no localization of its own time
                v = d.get(key)
                shown = min(v, top * 0.97) if v is not None else args.threshold * 1.5
                ax.bar(i + shift, shown, width, color=colour, hatch=None if v is not None else "//")
                if v is not None and v > top * 0.97:
                    ax.annotate(f"{v:.2f}", (i + shift, shown), textcoords="offset points", xytext=(0, 2),
                                ha="center", fontsize=6)
        ax.set_ylim(0, top)
        ax.set_ylabel(ylabel)
    axes[0].axhline(args.threshold, color="k", linestyle="--", linewidth=1)
    axes[0].legend(handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in ("tab:blue", "tab:orange")],
                   labels=["against the map of its time (hatched: lost)", "against the final map"], fontsize=8)
    axes[1].set_xticks(list(range(len(names))))
    axes[1].set_xticklabels([label + ("*" if own[n]["kind"] != "observation" else "") for n, label in
                             zip(names, labels)], rotation=60, fontsize=8)
    axes[1].set_xlabel("sortie (start time; * rich or first session)")
    fig.suptitle("regression: " + os.path.basename(os.path.normpath(args.regression)))
    fig.tight_layout()
    out = args.out or os.path.join(args.regression, "regression.png")
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
