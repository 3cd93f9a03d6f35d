#!/usr/bin/env python3
"""Top view of an estimated trajectory (after alignment) against the ground truth.

Usage: trajectory.py DATA.json OUT.png, where DATA.json is written by `adequa eval --plot`:
{"title", "subtitle", "label_est", "gt": [[a, b], ...], "est": [[a, b], ...]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    with open(sys.argv[1]) as f:
        d = json.load(f)
    fig, ax = plt.subplots(figsize=(7, 6))
    gt = d.get("gt", [])
    est = d.get("est", [])
    if gt:
        ax.plot([p[0] for p in gt], [p[1] for p in gt], "-", color="0.3", lw=1.5, label="ground truth")
        ax.plot(gt[0][0], gt[0][1], "o", color="0.3", ms=6)
    if est:
        ax.plot([p[0] for p in est], [p[1] for p in est], "-", color="tab:red", lw=1.2, label=d.get("label_est", "estimate"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("m")
    ax.set_ylabel("m")
    title = d.get("title", "trajectory")
    if d.get("subtitle"):
        title += "\n" + d["subtitle"]
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110, format="png")


if __name__ == "__main__":
    main()
