#!/usr/bin/env python3
"""How a vehicle that starts from its GNSS receiver alone fares against one that starts from its
GNSS/INS reference trajectory: the quick scenario on held-out seeds (2, 3 and 4), a map from the
midday sortie's even frames (ground-truth poses), then every later sortie localized with
Omega(f_rank, 0.2) from `--initial-pose reference` and from `--initial-pose gnss` (the first
frames relocalized around the latest /gnss/fix until one succeeds). For each run: frames
localized, false localizations (more than 0.5 m from the truth), rms_gt, relocalization attempts,
and the first frame localized.

Usage: bench/paper/gnss_start.py [--seeds 2 3 4] [--work build/paper/gnss] [--out bench/paper/results]
"""
import argparse
import glob
import json
import os

from perennial_cli import ROOT, perennial as _perennial

STARTS = ["reference", "gnss"]


def perennial(args, what):
    return _perennial(args, what, "gnss_start")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 4])
    parser.add_argument("--work", default=os.path.join(ROOT, "build", "paper", "gnss"))
    parser.add_argument("--out", default=os.path.join(ROOT, "bench", "paper", "results"))
    args = parser.parse_args()
    rows = []
    for seed in args.seeds:
        sim = os.path.join(args.work, f"quick{seed}")
        if not os.path.exists(os.path.join(sim, "manifest.json")):
            perennial(["simulate", "--scenario", "quick", "--seed", str(seed), "--out", sim, "--quiet"], f"simulate seed {seed}")
        sorties = sorted(glob.glob(os.path.join(sim, "sortie_*.mcap")))
        map_path = os.path.join(sim, "map.db")
        if os.path.exists(map_path):
            os.remove(map_path)
        perennial(["map", "build", "--sortie", sorties[0], "--poses", "ground-truth", "--frames", "::2", "--quiet",
                   "--out", map_path], f"map seed {seed}")
        for sortie in sorties[1:]:
            row = {"seed": seed, "sortie": os.path.basename(sortie)}
            for start in STARTS:
                records = os.path.join(args.work, f"{seed}_{start}.json")
                r = perennial(["localize", "--quiet", "--map", map_path, "--sortie", sortie, "--ranking", "frank",
                               "--sr", "0.2", "--initial-pose", start, "--out", records],
                              f"seed {seed} {os.path.basename(sortie)} {start}")
                with open(records) as f:
                    per_frame = json.load(f)["records"]
                first = next((i for i, x in enumerate(per_frame) if x.get("localized")), None)
                row[start] = {k: r[k] for k in ("iterations", "localized", "false_localized", "rms_gt_m", "relocalizations")}
                row[start]["first_localized_frame"] = first
            rows.append(row)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "gnss_start.json"), "w") as f:
        json.dump(rows, f, indent=1)
    print("| seed | sortie | " + " | ".join(f"{s}: localized, false, rms_gt, relocalizations, first" for s in STARTS) + " |")
    print("|---|---|" + "---|" * len(STARTS))
    for row in rows:
        cells = []
        for s in STARTS:
            r = row[s]
            rms = "n/a" if r["rms_gt_m"] is None else f"{r['rms_gt_m']:.3f}"
            first = "-" if r["first_localized_frame"] is None else r["first_localized_frame"]
            cells.append(f"{r['localized']}/{r['iterations']}, {r['false_localized']}, {rms}, {r['relocalizations']}, {first}")
        print(f"| {row['seed']} | {row['sortie'][10:26]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
