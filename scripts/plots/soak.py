#!/usr/bin/env python3
"""Soak plot: resident memory over the frames of a long run, with the map size and the fit.

Usage: soak.py DATA.json OUT.png, where DATA.json is written by scripts/soak:
{"runs": [{"algorithm", "map_entry", "frame": [...], "rss_bytes": [...], "map_size": [...],
           "fit": {"intercept_bytes", "bytes_per_map_entry", "bytes_per_frame", "r2"}}]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    runs = d["runs"]
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 3.6 * len(runs)), squeeze=False)
    for ax, r in zip(axes[:, 0], runs):
        fr, rss, m = r["frame"], r["rss_bytes"], r["map_size"]
        f = r["fit"]
        ax.plot(fr, [x / 2**20 for x in rss], ".", ms=2, color="tab:blue", label="resident memory (VmRSS)")
        if "bytes_per_map_entry" in f:
            pred = [(f["intercept_bytes"] + f["bytes_per_map_entry"] * s + f["bytes_per_frame"] * k) / 2**20 for k, s in zip(fr, m)]
            ax.plot(fr, pred, "-", color="tab:red", lw=1,
                    label=f"fit: {f['bytes_per_map_entry']:.0f} B/{r['map_entry']} + {f['bytes_per_frame']:.0f} B/frame (r² {f['r2']:.3f})")
        ax.set_xlabel("frame")
        ax.set_ylabel("MiB")
        ax.set_title(f"{r['algorithm']}: resident memory over {len(set(fr))} sampled frames")
        ax2 = ax.twinx()
        ax2.plot(fr, m, "-", color="tab:green", lw=1, label=f"{r['map_entry']}s")
        ax2.set_ylabel(f"{r['map_entry']}s")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
