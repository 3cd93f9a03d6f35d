#!/usr/bin/env python3
"""HOOFR-SLAM's accuracy over the benchmark's rendered worlds (bench/hoofr_worlds): per world,
KITTI translation error, ATE as a share of the path, loop closures true and false, and time per
frame, one marker per extractor, the targets drawn as lines.

Usage: hoofr_worlds.py OUT.png worlds-hoofr.json [worlds-orb.json ...]
(each JSON is the adequa.hoofr-worlds/1 table that bench/hoofr_worlds writes).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(png_path, tables):
    runs = []
    for path in tables:
        with open(path) as f:
            runs.append(json.load(f))
    names = [w["world"]["name"] for w in runs[0]["worlds"]]
    x = list(range(len(names)))
    fig, axes = plt.subplots(4, 1, figsize=(12, 11), sharex=True)
    panels = [
        ("KITTI t_err (%)", lambda w: w["corrected"]["kitti_t_err_percent"], 1.0, True),
        ("ATE (% of path)", lambda w: w["corrected"]["ate_percent_of_path"], 0.5, True),
        ("loop closures", None, None, False),
        ("wall ms per frame\n(as run: loaded times\nin the checked-in run)", lambda w: w["ms_per_frame"], 33.0, False),
    ]
    markers = ["o", "s", "^", "D"]
    width = 0.8 / max(1, len(runs))
    for ax, (title, get, target, log) in zip(axes, panels):
        for k, run in enumerate(runs):
            by_name = {w["world"]["name"]: w for w in run["worlds"]}
            label = run["extractor"]
            if get is None:
                true = [by_name[n]["true_loops"] if n in by_name else 0 for n in names]
                false = [by_name[n]["false_loops"] if n in by_name else 0 for n in names]
                xs = [i - 0.4 + width * (k + 0.5) for i in x]
                ax.bar(xs, true, width=width, label=f"{label}: true", color=f"C{k}")
                ax.bar(xs, false, width=width, bottom=true, label=f"{label}: false", color="red", hatch="//")
                continue
            ys = [get(by_name[n]) if n in by_name else float("nan") for n in names]
            ax.plot(x, ys, markers[k % len(markers)], label=label, color=f"C{k}", ms=6)
        if target is not None:
            ax.axhline(target, color="black", lw=1, ls="--", label="target")
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(title)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(names, rotation=70, ha="right", fontsize=7)
    fig.suptitle("HOOFR-SLAM on rendered stereo worlds (bench/hoofr_worlds)")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
