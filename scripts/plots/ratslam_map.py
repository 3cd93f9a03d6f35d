#!/usr/bin/env python3
"""Top view of a RatSLAM run: the experience map (nodes and links) and the dead-reckoned
odometry, both aligned onto the ground truth by a 2-D similarity when there is one.
Usage: ratslam_map.py DATA.json OUT.png (DATA written by algorithms/ratslam/algorithm.cpp)."""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    data = json.load(open(sys.argv[1]))
    fig, ax = plt.subplots(figsize=(8, 8))
    gt = data.get("ground_truth", [])
    if gt:
        ax.plot([p[0] for p in gt], [p[1] for p in gt], color="black", lw=1.0, label="ground truth")
    odo = data.get("odometry", [])
    if odo:
        ax.plot([p[0] for p in odo], [p[1] for p in odo], color="tab:orange", lw=0.8, alpha=0.8,
                label="dead reckoning" + (f" (RMSE {data['odometry_error_m']:.2f} m)" if "odometry_error_m" in data else ""))
    nodes = data.get("nodes", [])
    for a, b in data.get("links", []):
        if a < len(nodes) and b < len(nodes):
            ax.plot([nodes[a][0], nodes[b][0]], [nodes[a][1], nodes[b][1]], color="tab:blue", lw=0.6, alpha=0.6)
    if nodes:
        ax.scatter([p[0] for p in nodes], [p[1] for p in nodes], s=6, color="tab:blue", zorder=3,
                   label="experience map" + (f" (RMSE {data['map_error_m']:.2f} m)" if "map_error_m" in data else ""))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(data.get("title", "RatSLAM"), fontsize=9)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
