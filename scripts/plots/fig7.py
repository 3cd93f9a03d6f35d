#!/usr/bin/env python3
"""Fig. 7 of the paper, redone: acceleration % per block for each mapping, and time per frame.

Usage: fig7.py DATA.json OUT.png, where DATA.json is written by `adequa reproduce`
(harness/report/report.cpp): {"title", "rows": [block labels],
 "series": [{"label", "values": [pct or null per row], "paper": bool}],
 "frames": [{"label", "ms", "std", "paper": bool}]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    rows, series, frames = d["rows"], d["series"], d["frames"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    n = max(1, len(series))
    width = 0.8 / n
    cmap = plt.get_cmap("tab10")
    for i, s in enumerate(series):
        xs = [k + (i - (n - 1) / 2) * width for k in range(len(rows))]
        vals = [v if v is not None else 0.0 for v in s["values"]]
        bars = ax1.bar(xs, vals, width=width, label=s["label"], color=cmap(i % 10),
                       hatch="//" if s.get("paper") else None, alpha=0.6 if s.get("paper") else 1.0)
        for b, v in zip(bars, s["values"]):
            if v is None:
                ax1.annotate("n/a", (b.get_x() + b.get_width() / 2, 0), ha="center", va="bottom", fontsize=7)
    ax1.axhline(0, color="0.3", lw=0.8)
    ax1.set_xticks(range(len(rows)))
    ax1.set_xticklabels(rows, rotation=20)
    ax1.set_ylabel("acceleration %  = (1 - t / t_base) x 100")
    ax1.set_title("acceleration per block")
    ax1.legend(fontsize=7)
    labels = [f["label"] for f in frames]
    ms = [f["ms"] for f in frames]
    err = [f.get("std", 0) for f in frames]
    colours = ["0.6" if f.get("paper") else cmap(3) for f in frames]
    ax2.bar(range(len(frames)), ms, yerr=err, color=colours, capsize=3)
    ax2.set_xticks(range(len(frames)))
    ax2.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
    ax2.set_ylabel("ms per frame (sum of the table's blocks)")
    ax2.set_title("time per frame (grey: the paper)")
    fig.suptitle(d.get("title", ""))
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
