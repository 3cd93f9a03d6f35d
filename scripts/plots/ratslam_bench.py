#!/usr/bin/env python3
"""Per-block RatSLAM cost against the number of learnt templates (the seed paper's central
finding: the local view grows linearly, the pose cells stay flat), from bench_ratslam's Google
Benchmark JSON output.
Usage: ratslam_bench.py BENCH.json OUT.png
  (BENCH.json from: bench_ratslam --benchmark_out=BENCH.json --benchmark_out_format=json)"""
import json
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SERIES = {
    "BM_FB1_Frame/{n}/0": "FB1 local view (cpu)",
    "BM_FB1_Frame/{n}/1": "FB1 local view (cpu_pool)",
    "BM_FB2_Frame/{n}": "FB2 view cells",
    "BM_FB5_Relax/{n}": "FB5 relaxation, n experiences + n links (per action frame)",
    "BM_FB4_PlanToGoal/{n}": "FB4 plan to goal, n experiences (once per goal)",
}
FLAT = {"BM_PoseCellStep/0": "FB3 pose cells (cpu)", "BM_PoseCellStep/1": "FB3 pose cells (cpu_pool)"}
SCALE = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def main():
    data = json.load(open(sys.argv[1]))
    times = {}
    for b in data["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        times[b["name"]] = b["cpu_time"] * SCALE[b.get("time_unit", "ns")]  # ms
    sizes = sorted({int(n.split("/")[1]) for n in times if n.startswith("BM_FB1_Frame/")})
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for pattern, label in SERIES.items():
        xs, ys = [], []
        for n in sizes:
            k = pattern.format(n=n)
            if k in times:
                xs.append(n)
                ys.append(times[k])
        if xs:
            ax.plot(xs, ys, marker="o", label=label)
    for k, label in FLAT.items():
        if k in times and sizes:
            ax.plot([sizes[0], sizes[-1]], [times[k]] * 2, ls="--", label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("learnt templates (= experiences for FB4/FB5)")
    ax.set_ylabel("CPU time per frame (ms)")
    ax.set_title("RatSLAM per-block cost against map size (New College preset)", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
