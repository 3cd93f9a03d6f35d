#!/usr/bin/env python3
"""Fig. 7 of the paper, redone for reading: speed-up per block for each mapping, and time per frame.

Usage: fig7.py DATA.json OUT.png, where DATA.json is written by `adequa reproduce`
(harness/report/report.cpp): {"title", "rows": [block labels],
 "series": [{"label", "values": [acceleration % or null], "speedup": [t_base / t or null], "paper": bool}],
 "frames": [{"label", "ms", "std", "ci95", "paper": bool}]}.

Speed-ups are ratios on a log axis with the 1x line drawn (an acceleration of -35 000 % is a
ratio of 0.003, which a linear percentage axis would flatten everything else against); the
paper's values are markers without error bars; mappings stay in the order of the data (the
tables' order); legends sit outside the data.
"""
import json
import sys

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def ratios(s):
    if "speedup" in s:
        return s["speedup"]
    # Older data: acceleration % = (1 - t / t_base) x 100.
    return [None if v is None or v >= 100 else 100.0 / (100.0 - v) for v in s["values"]]


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    rows, series, frames = d["rows"], d["series"], d["frames"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(14, 5.2), gridspec_kw={"width_ratios": [3, 2]})
    ours = [s for s in series if not s.get("paper")]
    paper = [s for s in series if s.get("paper")]
    cmap = plt.get_cmap("tab10")
    n = max(1, len(ours))
    width = 0.8 / n
    for i, s in enumerate(ours):
        xs = [k + (i - (n - 1) / 2) * width for k in range(len(rows))]
        r = ratios(s)
        # Bars grow from the 1x line up (faster) or down (slower).
        heights = [(v - 1.0) if v is not None else 0.0 for v in r]
        ax1.bar(xs, heights, bottom=1.0, width=width, label=s["label"], color=cmap(i % 10))
        for x, v in zip(xs, r):
            if v is None:
                ax1.annotate("n/a", (x, 1.0), ha="center", va="bottom", fontsize=7)
    markers = ["D", "^", "s", "v"]
    for j, s in enumerate(paper):
        r = ratios(s)
        pts = [(k, v) for k, v in enumerate(r) if v is not None and v > 0]
        if pts:
            ax1.scatter([p[0] for p in pts], [p[1] for p in pts], marker=markers[j % len(markers)], s=55, color="black",
                        facecolors="none" if j else "black", zorder=5, label=s["label"])
    ax1.set_yscale("log")
    fmt = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}x")
    ax1.yaxis.set_major_formatter(fmt)
    lo, hi = ax1.get_ylim()
    # Label minor ticks only when the axis spans less than a decade (else they overlap).
    ax1.yaxis.set_minor_formatter(fmt if hi / lo < 10 else matplotlib.ticker.NullFormatter())
    ax1.axhline(1.0, color="0.2", lw=1.0)
    ax1.set_xticks(range(len(rows)))
    ax1.set_xticklabels(rows, rotation=20)
    ax1.set_ylabel("speed-up  t_base / t  (log; 1x = as fast)")
    ax1.set_title("speed-up per block")
    ax1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2, frameon=False)

    measured = [f for f in frames if not f.get("paper")]
    published = [f for f in frames if f.get("paper")]
    xs = list(range(len(measured)))
    ms = [f["ms"] for f in measured]
    err = [f.get("ci95") or 0.0 for f in measured]
    ax2.bar(xs, ms, yerr=err, color=cmap(3), capsize=3, label="ours (95 % CI over run means)")
    if published:
        px = [len(measured) + k for k in range(len(published))]
        ax2.scatter(px, [f["ms"] for f in published], marker="D", color="black", zorder=5, label="the paper")
    labels = [f["label"] for f in measured] + [f["label"] for f in published]
    ax2.set_xticks(range(len(labels)))
    ax2.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
    positive = [v for v in ms + [f["ms"] for f in published] if v and v > 0]
    if positive and max(positive) / min(positive) > 20:
        ax2.set_yscale("log")
    ax2.axhline(33.0, color="0.5", lw=0.8, ls="--")
    ax2.annotate("33 ms budget", (len(labels) - 0.5, 33.0), ha="right", va="bottom", fontsize=7, color="0.4")
    ax2.set_ylabel("ms per frame (sum of the table's blocks)")
    ax2.set_title("time per frame")
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.30), frameon=False)
    fig.suptitle(d.get("title", ""))
    fig.tight_layout()
    fig.savefig(png_path, dpi=110, bbox_inches="tight")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
