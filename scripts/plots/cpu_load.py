#!/usr/bin/env python3
"""CPU load per core over one run, one panel per mapping (the paper's Figs. 8-9): in each panel
one line per core, the busy share of the core in each ~100 ms interval, from the per-cpu counters
of /proc/stat.

Usage: cpu_load.py DATA.json OUT.png, where DATA.json is written by `adequa reproduce`
(harness/report/report.cpp): {"title", "panels": [{"title", "source": "file and run the numbers
come from", "series": [{"label": "cpu0", "t": [s], "y": [%]}]}]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    panels = d["panels"]
    n = max(1, len(panels))
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.4 * n + 0.8), squeeze=False, sharey=True)
    cmap = plt.get_cmap("tab10")
    for ax, p in zip(axes[:, 0], panels):
        for i, s in enumerate(p["series"]):
            ax.plot(s["t"], s["y"], lw=1.0, marker="." if len(s["t"]) < 30 else None,
                    color=cmap(i % 10), label=s["label"])
        ax.set_ylim(0, 105)
        ax.set_xlim(left=0)
        ax.set_ylabel("core busy %")
        ax.set_title(p.get("title", ""), fontsize=9, loc="left")
        if p.get("source"):
            ax.text(1.0, 1.02, "data: " + p["source"], transform=ax.transAxes, ha="right", fontsize=7, color="0.35")
        if p["series"]:
            ax.legend(fontsize=7, ncol=min(4, len(p["series"])), loc="upper right")
    axes[-1, 0].set_xlabel("time since the run began (s)")
    fig.suptitle(d.get("title", ""))
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
