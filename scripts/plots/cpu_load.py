#!/usr/bin/env python3
"""CPU load over a run, per mapping (the paper's Figs. 8-9): process CPU time over wall time
(solid) and each unit's busy share from the run records (dashed).

Usage: cpu_load.py DATA.json OUT.png, where DATA.json is written by `adequa reproduce`:
{"title", "series": [{"label", "t": [s], "y": [%], "dashed": bool}]}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    cmap = plt.get_cmap("tab10")
    for i, s in enumerate(d["series"]):
        ax.plot(s["t"], s["y"], lw=1.0, ls="--" if s.get("dashed") else "-", color=cmap(i % 10), label=s["label"])
    ax.set_ylim(0, 105)
    ax.set_xlabel("time in the run (s)")
    ax.set_ylabel("load %")
    ax.set_title(d.get("title", ""))
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
