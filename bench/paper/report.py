#!/usr/bin/env python3
"""Writes report.md and its plots from the results.json of bench/paper/run.py.

Usage: bench/paper/report.py [RESULTS_DIR]   (default bench/paper/results)
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
POLICY_LABEL = {"f0:1.0": "Ω(f0, 1.0)", "frank:0.2": "Ω(frank, 0.2)", "frand:0.2": "Ω(frand, 0.2)",
                "forig:0.2": "Ω(forig, 0.2)"}
POLICY_STYLE = {"f0:1.0": ("tab:blue", "o"), "frank:0.2": ("tab:green", "x"), "frand:0.2": ("tab:red", "s"),
                "forig:0.2": ("tab:purple", "+")}
THRESHOLD = 0.10  # the paper's coverage threshold (m), also its "under 10 cm" line
# The paper's values (IV 2018, section IV), where it gives one.
PAPER_RICH = {"city": 4, "parking-lot": 9, "quick": None}
PAPER_BUDGET = {"city": "75k", "parking-lot": "150k", "quick": "7k"}


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def spread(xs):
    xs = [x for x in xs if x is not None]
    return (min(xs), max(xs)) if xs else (None, None)


def fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}f}"


def fmt_ms(values, digits=3):
    m, (lo, hi) = mean(values), spread(values)
    if m is None:
        return "–"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def rms(run, metric):
    """The RMS of a localization run; None when it localized nothing."""
    if run is None or not run.get("localized"):
        return None
    v = run.get(metric)
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def label_of(sortie):
    return sortie.split("_", 2)[-1].replace("T", " ").replace("-", ":")[-5:] if "T" in sortie else sortie


def step_rms(step, policy, metric):
    ev = step.get("evaluation")
    return rms(ev.get(policy) if ev else None, metric)


def under(values):
    vs = [v for v in values]
    return sum(1 for v in vs if v is not None and v <= THRESHOLD) / len(vs) if vs else None


def plot_rms(world, runs, budgets, metric, path):
    """Per sortie, each policy's RMS (mean over seeds, min-max bars) per map: the map of its time
    for each budget, and the final map of the paper's budget (the regression)."""
    panels = [(b, False) for b in budgets] + [(PAPER_BUDGET[world], True)]
    sorties = runs[0]["sorties"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(12, 2.4 * len(panels)), sharex=True, sharey=True)
    for ax, (budget, regression) in zip(axes, panels):
        for policy, (colour, marker) in POLICY_STYLE.items():
            xs, ys, lo, hi = [], [], [], []
            for k in range(len(sorties)):
                if regression:
                    vals = [rms(r["regression"][budget][k][policy], metric) for r in runs]
                else:
                    vals = [step_rms(r["steps"][budget][k], policy, metric) for r in runs]
                m = mean(vals)
                if m is None:
                    continue
                a, b = spread(vals)
                xs.append(k)
                ys.append(m)
                lo.append(m - a)
                hi.append(b - m)
            ax.errorbar(xs, ys, yerr=[lo, hi], fmt=marker, color=colour, label=POLICY_LABEL[policy], capsize=2,
                        markersize=5, linewidth=0.8)
        # Rich sessions (of any seed): grey background, darker where more seeds chose it.
        for k in range(len(sorties)):
            n = sum(1 for r in runs if r["steps"][budget][k]["ingest"]["kind"] in ("rich", "first"))
            if n:
                ax.axvspan(k - 0.45, k + 0.45, color="grey", alpha=0.12 * n)
        ax.axhline(THRESHOLD, color="k", linestyle="--", linewidth=0.8)
        ax.set_yscale("log")
        ax.set_ylabel(f"{metric} (m)")
        ax.set_title(f"{world}, {'regression: final ' + budget + ' map' if regression else budget + ' map of its time'}",
                     fontsize=9)
    axes[0].legend(fontsize=7, ncol=4, loc="upper left")
    axes[-1].set_xticks(range(len(sorties)))
    axes[-1].set_xticklabels([label_of(s) for s in sorties], rotation=90, fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sessions(world, run, budgets, path):
    """The paper's stacked bars: after each rich session, how many landmarks each rich session
    triangulated are in the map, per budget (one seed)."""
    fig, axes = plt.subplots(1, len(budgets), figsize=(4.2 * len(budgets), 3.4), sharey=True)
    names = []
    for budget in budgets:
        for step in run["steps"][budget]:
            if step["map"]:
                for s in step["map"]["sessions"]:
                    if s["kind"] == "rich" and s["name"] not in names:
                        names.append(s["name"])
    colours = plt.cm.tab20.colors
    for ax, budget in zip(axes, budgets):
        stages = [st for st in run["steps"][budget] if st["map"]]
        for i, st in enumerate(stages):
            bottom = 0
            for s in st["map"]["sessions"]:
                if s["kind"] != "rich":
                    continue
                c = colours[names.index(s["name"]) % len(colours)]
                ax.bar(i, s["created"], bottom=bottom, color=c, label=label_of(s["name"]) if i == len(stages) - 1 else None)
                bottom += s["created"]
        ax.set_xticks(range(len(stages)))
        ax.set_xticklabels([label_of(st["sortie"]) for st in stages], rotation=90, fontsize=7)
        ax.set_title(f"{world} seed {run['seed']}, {budget}", fontsize=9)
    axes[0].set_ylabel("landmarks, by the rich session that made them")
    axes[-1].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robs_of(step, key):
    ev = step.get("evaluation")
    if not ev or not ev.get(key):
        return None
    return ev[key].get("r_obs_vs_f0")


def plot_robs(world, runs, budget, path):
    sorties = runs[0]["sorties"]
    keys = [("forig:0.2", "forig, with observation sessions", "tab:purple"),
            ("frank:0.2", "frank, with observation sessions", "tab:green"),
            ("frank:0.2:rich", "frank, without observation sessions", "tab:olive"),
            ("frand:0.2", "frand", "tab:red")]
    fig, ax = plt.subplots(figsize=(12, 3.2))
    width = 0.8 / len(keys)
    for j, (key, label, colour) in enumerate(keys):
        xs, ys, lo, hi = [], [], [], []
        for k in range(1, len(sorties)):
            vals = [robs_of(r["steps"][budget][k], key) for r in runs]
            m = mean(vals)
            if m is None:
                continue
            a, b = spread(vals)
            xs.append(k - 0.4 + (j + 0.5) * width)
            ys.append(m)
            lo.append(m - a)
            hi.append(b - m)
        ax.bar(xs, ys, width=width, color=colour, label=label, yerr=[lo, hi], capsize=1, error_kw={"linewidth": 0.6})
    ax.axhline(0.75, color="k", linestyle="--", linewidth=0.8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("r_obs at sr 0.2")
    ax.set_title(f"{world}, {budget} map of its time", fontsize=9)
    ax.set_xticks(range(len(sorties)))
    ax.set_xticklabels([label_of(s) for s in sorties], rotation=90, fontsize=7)
    ax.legend(fontsize=7, ncol=4, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def world_section(world, runs, out_dir, lines, figures):
    budgets = list(runs[0]["steps"].keys())
    seeds = [r["seed"] for r in runs]
    lines.append(f"## {world} (seeds {', '.join(map(str, seeds))})\n")
    n = len(runs[0]["sorties"])
    lines.append(f"{n} sorties, in time order. Mean over the seeds, [min, max] in brackets.\n")
    # Rich sessions.
    lines.append("| map | rich sessions (paper) | which | landmarks at the end | false localizations (all its runs) |")
    lines.append("| --- | --- | --- | --- | --- |")
    for budget in budgets:
        counts = [sum(1 for st in r["steps"][budget] if st["ingest"]["kind"] in ("rich", "first")) for r in runs]
        which = "; ".join(",".join(label_of(st["sortie"]) for st in r["steps"][budget]
                                   if st["ingest"]["kind"] in ("rich", "first")) for r in runs)
        total = [r["final_maps"][budget]["landmarks"] for r in runs]
        false = sum((ev or {}).get(p, {}).get("false_localized") or 0 for r in runs for st in r["steps"][budget]
                    for ev in [st.get("evaluation")] for p in (ev or {}))
        paper = f" ({PAPER_RICH[world]})" if budget == PAPER_BUDGET[world] and PAPER_RICH[world] else ""
        same = " (= none: never over budget)" if any(budget in r["same_as_unsummarized"] for r in runs) else ""
        lines.append(f"| {budget}{same} | {fmt_ms(counts, 1)}{paper} | {which} | {fmt_ms(total, 0)} | {false} |")
    figures[f"{world}_rich_sessions"] = {b: [[st["sortie"] for st in r["steps"][b] if st["ingest"]["kind"] in
                                             ("rich", "first")] for r in runs] for b in budgets}
    lines.append("")
    # RMS: share of sorties under 10 cm, and the worst sortie, per policy and map.
    for metric, what in (("rms_prior_m", "translation RMS between the odometry prior and the refined pose (the "
                                          "paper's metric)"),
                         ("rms_gt_m", "translation RMS against the simulator's ground truth")):
        lines.append(f"**{what}**: share of sorties at or under 0.10 m (a sortie that localized nothing counts as "
                     f"over), and the worst sortie's RMS, per map and policy.\n")
        lines.append("| map | " + " | ".join(POLICY_LABEL[p] for p in POLICY_LABEL) + " |")
        lines.append("| --- |" + " --- |" * len(POLICY_LABEL))
        rows = [(b, False) for b in budgets] + [(b, True) for b in budgets]
        for budget, regression in rows:
            cells = []
            for policy in POLICY_LABEL:
                shares, worst = [], []
                for r in runs:
                    if regression:
                        vals = [rms(x[policy], metric) for x in r["regression"][budget]]
                    else:
                        vals = [step_rms(st, policy, metric) for st in r["steps"][budget][1:]]
                    shares.append(under(vals))
                    worst.append(max((v if v is not None else float("inf")) for v in vals))
                    figures[f"{world}_{metric}_{'regression_' if regression else ''}{budget}_{policy}_seed{r['seed']}"] = vals
                w = max(worst)
                cells.append(f"{fmt_ms(shares, 2)}; worst {'a lost sortie' if w == float('inf') else fmt(w)}")
            lines.append(f"| {'final ' if regression else ''}{budget} | " + " | ".join(cells) + " |")
        lines.append("")
    # The regression: the final map against the map of its time, per sortie.
    lines.append("**The regression**: sorties whose RMS against the final map is worse than against the map of its "
                 "time by more than that RMS's own uncertainty (1/sqrt(2N) over its N localized frames), or that "
                 "localize in 5 % fewer frames; over the seeds and sorties after the first.\n")
    lines.append("| map | " + " | ".join(f"{POLICY_LABEL[p]} {m}" for p in ("f0:1.0", "frank:0.2")
                                        for m in ("rms_prior", "rms_gt")) + " |")
    lines.append("| --- |" + " --- |" * 4)
    for budget in budgets:
        cells = []
        for policy in ("f0:1.0", "frank:0.2"):
            for metric in ("rms_prior_m", "rms_gt_m"):
                worse = total = 0
                for r in runs:
                    for k, st in enumerate(r["steps"][budget]):
                        then = (st.get("evaluation") or {}).get(policy)
                        if not then or rms(then, metric) is None:
                            continue
                        final = r["regression"][budget][k][policy]
                        total += 1
                        tolerance = 1.0 / math.sqrt(2.0 * then["localized"])
                        if (rms(final, metric) is None or final["localized"] < 0.95 * then["localized"] or
                                rms(final, metric) > rms(then, metric) * (1.0 + tolerance)):
                            worse += 1
                figures[f"{world}_regression_worse_{budget}_{policy}_{metric}"] = [worse, total]
                cells.append(f"{worse} of {total}")
        lines.append(f"| {budget} | " + " | ".join(cells) + " |")
    lines.append("")
    # f_rank against f_0.
    for budget in budgets:
        ratios = []
        for r in runs:
            for st in r["steps"][budget][1:]:
                a, b = step_rms(st, "frank:0.2", "rms_gt_m"), step_rms(st, "f0:1.0", "rms_gt_m")
                if a is not None and b:
                    ratios.append(a / b)
        within = sum(1 for x in ratios if x <= 1.1) / len(ratios) if ratios else None
        lines.append(f"- {budget}: Ω(frank, 0.2) within 10 % of Ω(f0, 1.0) (rms_gt) on {fmt(within, 2)} of the "
                     f"sorties both localized; median ratio {fmt(sorted(ratios)[len(ratios) // 2] if ratios else None, 2)}.")
    lines.append("")
    # r_obs.
    lines.append("**r_obs** (per frame, the landmarks observed under the policy over those observed by the Ω(f0, 1.0) "
                 "run; mean over the frames where that run observed any, then over the sorties after the first), "
                 "against the map of its time; the sr sweep and the ranking without observation sessions on the "
                 f"paper's budget ({PAPER_BUDGET[world]}) only:\n")
    lines.append("| map | frank 0.1 | frank 0.2 | frank 0.3 | forig 0.1 | forig 0.2 | forig 0.3 | frank 0.2 without "
                 "observation sessions | frand 0.2 |")
    lines.append("| --- |" + " --- |" * 8)
    for budget in budgets:
        cells = []
        for key in ("frank:0.1", "frank:0.2", "frank:0.3", "forig:0.1", "forig:0.2", "forig:0.3", "frank:0.2:rich",
                    "frand:0.2"):
            if budget != PAPER_BUDGET[world] and key not in POLICY_LABEL:
                cells.append("–")  # the sr sweep and the rich-only ranking run on the paper's budget only
                continue
            per_seed = [mean([robs_of(st, key) for st in r["steps"][budget][1:]]) for r in runs]
            figures[f"{world}_robs_{budget}_{key}"] = per_seed
            cells.append(fmt_ms(per_seed, 2))
        lines.append(f"| {budget} | " + " | ".join(cells) + " |")
    lines.append("")
    # Plots.
    for metric in ("rms_prior_m", "rms_gt_m"):
        name = f"{world}_{metric[:-2]}.png"
        plot_rms(world, runs, budgets, metric, os.path.join(out_dir, name))
        lines.append(f"![{world} {metric}]({name})\n")
    name = f"{world}_sessions.png"
    plot_sessions(world, runs[0], budgets, os.path.join(out_dir, name))
    lines.append(f"![{world} rich sessions]({name})\n")
    name = f"{world}_robs.png"
    plot_robs(world, runs, PAPER_BUDGET[world], os.path.join(out_dir, name))
    lines.append(f"![{world} r_obs]({name})\n")


def real_section(path, lines, figures):
    """The real slices (real.py), next to the stock OpenCV peer (bench/peer_opencv)."""
    with open(path) as f:
        real = json.load(f)
    lines.append("## Real slices (bench/paper/real.py)\n")
    lines.append("Ω(f_0, 1.0); KITTI 07 without odometry (constant-velocity prior), so at every 4th and 6th frame the "
                 "car moves 2-3 m and accelerates between them. A false localization is a frame reported localized "
                 "more than 0.5 m from the truth.\n")
    lines.append("| slice | map frames | localized frames | keypoints | localized | false | rms_gt | ms / iteration |")
    lines.append("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in real["runs"]:
        rms_gt = r.get("rms_gt_m")
        rms_text = "–" if rms_gt is None else (f"{rms_gt * 1000:.2f} mm" if rms_gt < 0.01 else f"{rms_gt * 100:.2f} cm")
        lines.append(f"| {r['slice']} | {r['map_frames']} | {r['frames']} | {r['keypoints']} | "
                     f"{r['localized']}/{r['iterations']} | {r['false_localized']} | {rms_text} | "
                     f"{r['ms_per_iteration']:.2f} |")
        figures[f"real_{r['slice']}_{r['frames']}_{r['keypoints']}"] = r
    lines.append("")
    lines.append("The stock OpenCV peer (`bench_peer_opencv`, figures of bench/peer_opencv/README.md, ORB 2000, "
                 "brute-force matching, `solvePnPRansac`): KITTI 07 (`::2` / `1::2`) 80/80 at 2.82 m RMS (three "
                 "frames 10-18 m off; 2.05 cm with its map's points deeper than 500 m dropped), EuRoC 48/48 at "
                 "1.43 mm. On EuRoC the camera moves 2.3 mm over the excerpt, so the trivial estimate \"the mean map "
                 "position\" scores 1.12 mm and \"where the last map frame was\" 1.34 mm: that protocol cannot "
                 "tell a localizer from a guess, and the KITTI strides are the discriminating real protocol here.\n")


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "results")
    with open(os.path.join(out_dir, "results.json")) as f:
        results = json.load(f)
    lines = ["# The paper's evaluation, reproduced (generated by bench/paper/report.py)\n",
             f"Commit {results['commit']}{' (with local changes)' if results.get('dirty') else ''}; seeds "
             f"{', '.join(map(str, results['seeds']))} (seed 1 is the development seed and is not reported); one frame "
             f"in {results['stride']} localized, one in {results['ingest_stride']} ingested; "
             f"{results.get('wall_seconds', 0) / 60:.0f} min on {results['jobs']} jobs.\n"]
    figures = {}
    for world in results["worlds"]:
        runs = [r for r in results["runs"] if r["world"] == world]
        if runs:
            world_section(world, runs, out_dir, lines, figures)
    if os.path.exists(os.path.join(out_dir, "real.json")):
        real_section(os.path.join(out_dir, "real.json"), lines, figures)
    with open(os.path.join(out_dir, "figures.json"), "w") as f:
        json.dump(figures, f, indent=1)
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(os.path.join(out_dir, "report.md"))


if __name__ == "__main__":
    main()
