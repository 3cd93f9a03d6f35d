#!/usr/bin/env python3
"""The per-axis figures of `adequa sweep collect` (harness/sweep/collect.cpp).

Usage: sweep.py DATA.json OUT.png, where DATA.json is
  {"axis": "mapping", "title": "...", "series": {ALGORITHM: {VALUE: [mean frame ms of each job]}}}
One panel per algorithm (their times differ by orders of magnitude): a bar per value of the axis,
the mean over the jobs with that value, each job's own mean as a dot.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png):
    with open(data_path) as f:
        d = json.load(f)
    series = d["series"]
    names = sorted(series)
    fig, axes = plt.subplots(len(names), 1, figsize=(max(6, 0.5 * max(len(series[n]) for n in names) + 3), 3.2 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        values = sorted(series[name])
        means = [sum(series[name][v]) / len(series[name][v]) for v in values]
        xs = range(len(values))
        ax.bar(xs, means, color="tab:blue", alpha=0.6)
        for x, v in zip(xs, values):
            pts = series[name][v]
            ax.scatter([x] * len(pts), pts, color="black", s=8, zorder=3)
        ax.set_xticks(list(xs))
        ax.set_xticklabels([v if v else "(none)" for v in values], rotation=45 if len(values) > 4 else 0, ha="right" if len(values) > 4 else "center", fontsize=8)
        ax.set_ylabel("mean frame time (ms)")
        ax.set_title(name if name != "all" else "all algorithms", fontsize=9)
    fig.suptitle(d.get("title", ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
