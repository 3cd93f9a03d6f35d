#!/usr/bin/python3
"""merge-profiles.py OUT IN... — combines the measured times of several `adequa run` profiles
(adequa.profile/1, one unit kind each) into one profile with a time per unit kind, the input
`adequa partition` needs. The first input that has a kind for a block wins; the file is written
atomically."""
import json
import os
import sys

if len(sys.argv) < 3:
    sys.exit("usage: merge-profiles.py OUT IN...")
out, ins = sys.argv[1], sys.argv[2:]
merged = {"format": "adequa.profile/1", "blocks": {}, "meta": {"merged_from": ins}}
for path in ins:
    with open(path) as f:
        p = json.load(f)
    if p.get("format") != "adequa.profile/1":
        sys.stderr.write(f"{path}: format: found {p.get('format')!r}, expected 'adequa.profile/1'\n")
        sys.exit(2)
    for block, entry in p.get("blocks", {}).items():
        dst = merged["blocks"].setdefault(block, {"group": entry.get("group", block), "time_ms": {}})
        for kind, t in entry.get("time_ms", {}).items():
            dst["time_ms"].setdefault(kind, t)
tmp = f"{out}.tmp.{os.getpid()}"
with open(tmp, "w") as f:
    json.dump(merged, f, indent=2)
    f.write("\n")
os.replace(tmp, out)
