#!/usr/bin/env python3
"""Per-frame time of each block against a growing quantity (RatSLAM: templates learnt; the
paper's reason why RatSLAM misses 33 ms), or against the frame index.

Usage: growth.py DATA.json OUT.png, where DATA.json is written by `adequa reproduce`:
{"title", "xlabel", "ylabel", "series": [{"label", "x": [...], "y": [...]}], "fit": {...}}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def running_median(xs, ys, bins=30):
    if not xs:
        return [], []
    lo, hi = min(xs), max(xs)
    if hi <= lo:
        return [lo], [sorted(ys)[len(ys) // 2]]
    step = (hi - lo) / bins
    out_x, out_y = [], []
    for k in range(bins):
        sel = sorted(y for x, y in zip(xs, ys) if lo + k * step <= x < lo + (k + 1) * step or (k == bins - 1 and x == hi))
        if sel:
            out_x.append(lo + (k + 0.5) * step)
            out_y.append(sel[len(sel) // 2])
    return out_x, out_y


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    fig, ax = plt.subplots(figsize=(9, 5))
    cmap = plt.get_cmap("tab10")
    for i, s in enumerate(d["series"]):
        ax.scatter(s["x"], s["y"], s=4, alpha=0.25, color=cmap(i % 10))
        mx, my = running_median(s["x"], s["y"])
        ax.plot(mx, my, color=cmap(i % 10), lw=1.8, label=s["label"] + " (median)")
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_xlabel(d.get("xlabel", "x"))
    ax.set_ylabel(d.get("ylabel", "ms"))
    ax.set_title(d.get("title", ""))
    ax.axhline(33.0, color="red", lw=0.8, ls="--", label="33 ms (30 fps)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
