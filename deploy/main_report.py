#!/usr/bin/env python3
"""The main job's mesh report (deploy/run.sh): one vehicle's sorties in time order, each localized
online through the mesh (`perennial play --step`) and then uploaded and ingested (`perennial upload`).

usage:
  main_report.py line DIR NAME...    prints the line of each sortie NAME (stderr)
  main_report.py report DIR NAME...  writes DIR/mesh_report.json and DIR/mesh.png

DIR holds, per sortie NAME: NAME.play.summary.json and NAME.play.json (absent when there was no
map to localize against yet) and NAME.upload.json (the ingest report).
"""
import json
import os
import sys


def load(path):
    return json.load(open(path)) if os.path.exists(path) else None


def sortie(directory, name):
    """The figures of one sortie: what the online run gave, and what its ingest did to the map."""
    play = load(os.path.join(directory, name + ".play.summary.json"))
    upload = load(os.path.join(directory, name + ".upload.json"))
    if upload is None:
        sys.exit("main_report: %s has no %s.upload.json" % (directory, name))
    summarization = upload.get("summarization")
    row = {
        "sortie": name,
        "online": None,
        "session_kind": upload["kind"],
        "session_reason": upload["reason"],
        "landmarks_added": upload["landmarks_added"],
        "summarized_from": summarization["landmarks_before"] if summarization and summarization["removed"] else None,
        "map_landmarks": upload["landmarks_total"],
        "map_version": upload["version"],
    }
    if play is not None:
        row["online"] = {key: play[key] for key in (
            "iterations", "localized", "false_localized", "rms_gt_m", "rms_prior_m", "r_sel", "downlink_bytes_per_s",
            "downlink_bytes_per_iteration", "latency_ms")}
    return row


def line(row):
    o = row["online"]
    if o is None:
        online = "not localized online: the map was empty"
    else:
        rms = "%.4f m" % o["rms_gt_m"] if o["rms_gt_m"] is not None else "n/a"
        # false_localized: frames reported localized more than 0.5 m from the truth.
        online = "localized %3d/%3d (%s false)  rms_gt %s  downlink %5.1f kB/s  latency p50 %.1f ms p99 %.1f ms" % (
            o["localized"], o["iterations"], o["false_localized"], rms, o["downlink_bytes_per_s"] / 1e3,
            o["latency_ms"]["p50"], o["latency_ms"]["p99"])
    summarized = " (summarized from %d)" % row["summarized_from"] if row["summarized_from"] else ""
    return "mesh %-28s %s | session %-11s map %d landmarks%s" % (
        row["sortie"], online, row["session_kind"], row["map_landmarks"], summarized)


def plot(directory, rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_err, ax_sel, ax_map) = plt.subplots(3, 1, figsize=(10, 10))
    for row in rows:
        doc = load(os.path.join(directory, row["sortie"] + ".play.json"))
        if doc is None:
            continue
        frames = [r["frame"] for r in doc["records"]]
        errors = [r["gt_error_m"] if r["localized"] and r["gt_error_m"] is not None else float("nan")
                  for r in doc["records"]]
        label = "%s: %d/%d localized" % (row["sortie"], doc["localized"], doc["iterations"])
        ax_err.plot(frames, errors, ".", markersize=3, label=label)
        ax_sel.plot(frames, [r["selected"] for r in doc["records"]], "-", linewidth=1, label=row["sortie"])
    ax_err.set_ylabel("error vs ground truth (m)")
    ax_err.set_yscale("log")
    ax_err.set_xlabel("frame")
    ax_err.legend(fontsize=7)
    ax_err.set_title("One vehicle's sorties in time order: localized online through the mesh, then ingested")
    ax_sel.set_ylabel("landmarks sent per iteration")
    ax_sel.set_xlabel("frame")
    names = [r["sortie"][len("sortie_"):] for r in rows]
    colors = {"first": "tab:blue", "rich": "tab:red", "observation": "tab:green"}
    bars = ax_map.bar(names, [r["map_landmarks"] for r in rows],
                      color=[colors.get(r["session_kind"], "tab:gray") for r in rows])
    for bar, row in zip(bars, rows):
        ax_map.annotate(row["session_kind"], (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                        ha="center", va="bottom", fontsize=8)
    ax_map.set_ylabel("map landmarks after its ingest")
    ax_map.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("main_report: wrote", out, file=sys.stderr)


def main():
    if len(sys.argv) < 4 or sys.argv[1] not in ("line", "report"):
        sys.exit(__doc__)
    directory, names = sys.argv[2], sys.argv[3:]
    rows = [sortie(directory, n) for n in names]
    if sys.argv[1] == "line":
        for row in rows:
            print(line(row), file=sys.stderr)
        return
    report = os.path.join(directory, "mesh_report.json")
    with open(report, "w") as f:
        json.dump({"vehicle": "car-1", "sorties": rows}, f, indent=2)
    print("main_report: wrote", report, file=sys.stderr)
    plot(directory, rows, os.path.join(directory, "mesh.png"))


if __name__ == "__main__":
    main()
