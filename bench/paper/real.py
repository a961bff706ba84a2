#!/usr/bin/env python3
"""The real slices of the report: KITTI 07 and EuRoC V1_01 through `perennial`, with the
false-localization rate (frames reported localized more than 0.5 m from the truth) of every run.

KITTI 07: a map from the even frames, then the odd frames localized with Omega(f_0, 1.0) at every
2nd frame (the protocol of the tests), every 4th and every 6th (the car moves 2-3 m and
accelerates between them; KITTI has no odometry, so the prior is a constant-velocity guess), at
500, 1000 and 2000 keypoints. EuRoC V1_01: map [0, 47), localize [47, 95).

Usage: bench/paper/real.py [--data ../shared/data] [--work build/paper/real] [--out bench/paper/results]
"""
import argparse
import json
import os

from perennial_cli import ROOT, perennial as _perennial


def perennial(args, what):
    return _perennial(args, what, "real")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=os.environ.get("PERENNIAL_DATA_DIR", os.path.join(ROOT, "..", "shared", "data")))
    parser.add_argument("--work", default=os.path.join(ROOT, "build", "paper", "real"))
    parser.add_argument("--out", default=os.path.join(ROOT, "bench", "paper", "results"))
    args = parser.parse_args()
    if not os.path.isdir(args.data):
        raise SystemExit(f"real: the shared data folder {args.data} is absent (--data or PERENNIAL_DATA_DIR)")
    os.makedirs(args.work, exist_ok=True)
    os.makedirs(args.out, exist_ok=True)
    keep = ("iterations", "localized", "false_localized", "rms_gt_m", "rms_prior_m", "relocalizations", "verified",
            "ms_per_iteration")
    runs = []
    kitti = os.path.join(args.work, "kitti07.mcap")
    if not os.path.exists(kitti):
        perennial(["dataset", "import", "kitti", os.path.join(args.data, "kitti07"), "--out", kitti], "import KITTI 07")
    for keypoints in (500, 1000, 2000):
        m = os.path.join(args.work, f"kitti07_{keypoints}.db")
        if os.path.exists(m):
            os.remove(m)
        perennial(["map", "build", "--quiet", "--sortie", kitti, "--frames", "::2", "--keypoints", str(keypoints),
                   "--out", m], f"KITTI 07 map, {keypoints} keypoints")
        for stride in (2, 4, 6):
            r = perennial(["localize", "--quiet", "--map", m, "--sortie", kitti, "--frames", f"1::{stride}",
                           "--keypoints", str(keypoints), "--ranking", "f0", "--sr", "1.0"],
                          f"KITTI 07 1::{stride}, {keypoints} keypoints")
            runs.append({"slice": "KITTI 07", "map_frames": "::2", "frames": f"1::{stride}", "keypoints": keypoints,
                         **{k: r.get(k) for k in keep}})
    euroc = os.path.join(args.work, "euroc_v101.mcap")
    if not os.path.exists(euroc):
        perennial(["dataset", "import", "euroc", os.path.join(args.data, "euroc_v101"), "--out", euroc], "import EuRoC")
    m = os.path.join(args.work, "euroc.db")
    if os.path.exists(m):
        os.remove(m)
    perennial(["map", "build", "--quiet", "--sortie", euroc, "--frames", ":47", "--out", m], "EuRoC map")
    r = perennial(["localize", "--quiet", "--map", m, "--sortie", euroc, "--frames", "47:", "--ranking", "f0", "--sr",
                   "1.0"], "EuRoC localize")
    runs.append({"slice": "EuRoC V1_01", "map_frames": ":47", "frames": "47:", "keypoints": 2000,
                 **{k: r.get(k) for k in keep}})
    with open(os.path.join(args.out, "real.json"), "w") as f:
        json.dump({"runs": runs}, f, indent=1)
    print(os.path.join(args.out, "real.json"))


if __name__ == "__main__":
    main()
