#!/usr/bin/env python3
"""Gantt chart of a predicted schedule: one row per unit and per link direction.

Usage: gantt.py DATA.json OUT.png, where DATA.json is partition::gantt_data():
{"title", "rows": [row names], "bars": [{"row", "label", "start_ms", "end_ms", "kind"}], "makespan_ms"}.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(data_path, png_path):
    with open(data_path) as f:
        d = json.load(f)
    rows = d["rows"]
    y = {r: i for i, r in enumerate(rows)}
    labels = sorted({b["label"] for b in d["bars"] if b["kind"] == "block"})
    cmap = plt.get_cmap("tab20")
    colour = {lab: cmap(i % 20) for i, lab in enumerate(labels)}
    fig, ax = plt.subplots(figsize=(10, 1.0 + 0.6 * len(rows)))
    span = max(d.get("makespan_ms", 0.0), max((b["end_ms"] for b in d["bars"]), default=0.0)) or 1.0
    for b in d["bars"]:
        width = b["end_ms"] - b["start_ms"]
        block = b["kind"] == "block"
        ax.barh(y[b["row"]], width, left=b["start_ms"], height=0.6,
                color=colour.get(b["label"], "0.6") if block else "0.75",
                edgecolor="black", linewidth=0.5, hatch=None if block else "//")
        if width > 0.04 * span:
            ax.text(b["start_ms"] + width / 2, y[b["row"]], b["label"], ha="center", va="center", fontsize=7)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels(rows)
    ax.invert_yaxis()
    ax.set_xlabel("time in the frame (ms)")
    ax.set_title(d.get("title", "predicted schedule"))
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: gantt.py DATA.json OUT.png")
    main(sys.argv[1], sys.argv[2])
