#!/usr/bin/env python3
"""Top view (x, z) of a HOOFR-SLAM trajectory, with the ground truth and the loop closures.

Usage: hoofr_trajectory.py DATA.json OUT.png, where DATA.json is written by HoofrSlam::end_run:
{"title", "estimate": [[x, z], ...], "ground_truth": [[x, z], ...] (may be empty),
 "keyframes": [[x, z], ...], "loops": [[[x1, z1], [x2, z2]], ...]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    fig, ax = plt.subplots(figsize=(7, 7))
    if d.get("ground_truth"):
        g = d["ground_truth"]
        ax.plot([p[0] for p in g], [p[1] for p in g], color="0.5", lw=2, label="ground truth")
    e = d["estimate"]
    ax.plot([p[0] for p in e], [p[1] for p in e], color="tab:blue", lw=1.2, label="HOOFR-SLAM")
    k = d.get("keyframes", [])
    if k:
        ax.scatter([p[0] for p in k], [p[1] for p in k], s=8, color="tab:orange", label="keyframes", zorder=3)
    for i, (a, b) in enumerate(d.get("loops", [])):
        ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:red", lw=1, label="loop closure" if i == 0 else None)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(d.get("title", "HOOFR-SLAM trajectory"))
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
