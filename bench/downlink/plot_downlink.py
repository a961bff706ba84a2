#!/usr/bin/python3
"""The downlink's budget curve from bench_downlink --json: what was sent against the budget, and
the RMS and localized share the localization kept.

    bench/downlink/plot_downlink.py OUT.png RUN.json [RUN.json ...]
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out, *sources):
    # Several files of one world (budgets split over processes): one curve, the first's reference.
    data = json.load(open(sources[0]))
    for extra in sources[1:]:
        more = json.load(open(extra))
        data["runs"] += [r for r in more["runs"] if r["budget_bytes_per_s"] > 0]
    runs = [data["runs"][0]] + sorted(data["runs"][1:], key=lambda r: r["budget_bytes_per_s"])
    ref = runs[0]
    limited = [r for r in runs if r["budget_bytes_per_s"] > 0]
    budgets = [r["budget_bytes_per_s"] / 1e3 for r in limited]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.loglog(budgets, [r["sent_bytes_per_s"] / 1e3 for r in limited], "o-", label="sent (cache updates)")
    a.loglog(budgets, budgets, "k:", label="the budget")
    a.axhline(ref["sent_bytes_per_s"] / 1e3, color="C2", ls="--", label="cache, no budget")
    a.axhline(ref["naive_bytes_per_s"] / 1e3, color="C3", ls="--", label="selection sent whole")
    a.set_xlabel("downlink budget (kB/s)")
    a.set_ylabel("downlink payload (kB/s of the sorties' clock)")
    a.legend(fontsize=8)
    a.grid(True, which="both", alpha=0.3)
    b.semilogx(budgets, [r["rms_ratio_on_common_frames"] for r in limited], "o-", label="RMS / RMS without budget")
    b.semilogx(budgets, [r["localized"] / max(1, ref["localized"]) for r in limited], "s-",
               label="localized / localized without budget")
    b.axhline(1.05, color="k", ls=":", lw=0.8)
    b.axhline(1.0, color="k", lw=0.5)
    b.set_xlabel("downlink budget (kB/s)")
    b.set_ylabel("ratio to the run without a budget")
    b.legend(fontsize=8)
    b.grid(True, which="both", alpha=0.3)
    fig.suptitle("Downlink under a byte budget: %d sorties (%s cache), %s sr %.2f"
                 % (len(data["sorties"]), "warm" if data.get("warm") else "cold", data["ranking"], data["sr"]))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main(sys.argv[1], *sys.argv[2:])
