#!/usr/bin/env python3
"""The two figures of `adequa validate` (harness/report/validate.cpp).

Usage: validate.py DATA.json OUT.png, where DATA.json is one of
  {"plot": "scatter", "title", "points": [{"id", "predicted", "measured", "ci", "roles", "in_sample"}]}
      predicted against measured frame time on log-log axes, one point per mapping, the 1:1 line,
      the partitioner's choice and the paper's mapping marked;
  {"plot": "sorted", "title", "bars": [{"id", "measured", "ci", "predicted", "roles"}]}
      measured time per mapping, sorted, with 95 % CIs (and the prediction as a marker).
"""
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

PLAIN = FuncFormatter(lambda v, _: f"{v:g}")


def finite(v):
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def scatter(d, png):
    pts = [p for p in d["points"] if finite(p["predicted"]) and finite(p["measured"]) and p["predicted"] > 0 and p["measured"] > 0]
    fig, ax = plt.subplots(figsize=(8, 5.5))
    groups = [
        ("out of sample", lambda p: not p["in_sample"], dict(marker="o", color="tab:blue", s=22, alpha=0.8)),
        ("in sample (fitted on)", lambda p: p["in_sample"], dict(marker="s", color="tab:gray", s=30, alpha=0.8)),
    ]
    for label, sel, style in groups:
        xs = [p["predicted"] for p in pts if sel(p)]
        ys = [p["measured"] for p in pts if sel(p)]
        es = [p["ci"] if finite(p["ci"]) else 0 for p in pts if sel(p)]
        if xs:
            ax.errorbar(xs, ys, yerr=es, fmt="none", ecolor=style["color"], alpha=0.4, lw=0.8)
            ax.scatter(xs, ys, label=label, **style)
    for role, label, style in [
        ("partitioner", "partitioner's choice", dict(marker="*", color="tab:red", s=220, zorder=5)),
        ("paper", "paper's mapping", dict(marker="D", facecolors="none", edgecolors="tab:green", s=110, linewidths=2, zorder=6)),
    ]:
        sel = [p for p in pts if role in p["roles"]]
        if sel:
            ax.scatter([p["predicted"] for p in sel], [p["measured"] for p in sel], label=label, **style)
    if pts:
        lo = min(min(p["predicted"] for p in pts), min(p["measured"] for p in pts)) / 1.3
        hi = max(max(p["predicted"] for p in pts), max(p["measured"] for p in pts)) * 1.3
        ax.plot([lo, hi], [lo, hi], color="black", lw=1, ls="--", label="1:1 (exact prediction)")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(PLAIN)
        axis.set_minor_formatter(PLAIN)
    ax.set_xlabel("predicted frame time (ms)")
    ax.set_ylabel("measured frame time (ms, mean over runs, 95 % CI)")
    ax.set_title(d.get("title", ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def sorted_bars(d, png):
    bars = [b for b in d["bars"] if finite(b["measured"])]
    fig, ax = plt.subplots(figsize=(max(7, 0.28 * len(bars) + 3), 5))
    xs = list(range(len(bars)))
    colors = []
    for b in bars:
        if "partitioner" in b["roles"]:
            colors.append("tab:red")
        elif "paper" in b["roles"]:
            colors.append("tab:green")
        elif any(r.startswith("all-") for r in b["roles"]):
            colors.append("tab:gray")
        else:
            colors.append("tab:blue")
    ax.bar(xs, [b["measured"] for b in bars], yerr=[b["ci"] if finite(b["ci"]) else 0 for b in bars], color=colors, capsize=2)
    px = [x for x, b in zip(xs, bars) if finite(b["predicted"])]
    py = [b["predicted"] for b in bars if finite(b["predicted"])]
    ax.scatter(px, py, marker="_", s=120, color="black", zorder=5, label="predicted")
    ax.set_xticks(xs)
    ax.set_xticklabels([b["id"] for b in bars], rotation=90, fontsize=7)
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(PLAIN)
    ax.set_ylabel("measured frame time (ms)")
    ax.set_title(d.get("title", ""), fontsize=10)
    from matplotlib.patches import Patch

    handles = [Patch(color="tab:red", label="partitioner's choice"), Patch(color="tab:green", label="paper's mapping"),
               Patch(color="tab:gray", label="single-kind (in sample)"), Patch(color="tab:blue", label="other mappings")]
    handles.append(ax.collections[-1] if py else Patch(color="black", label="predicted"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    if d.get("plot") == "sorted":
        sorted_bars(d, png_path)
    else:
        scatter(d, png_path)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
