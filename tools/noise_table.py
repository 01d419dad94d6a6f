#!/usr/bin/env python3
"""Print docs/RESULTS.md's noise table from `gail-footstep evaluate --json` files.

    tools/noise_table.py LABEL=FILE.json [LABEL=FILE.json ...]

Each row: traversed, falls, stalls, ascended and descended (of the worlds that have that part),
the 1st percentile of the touchdowns' edge distance, and the sets the policy planned."""

from __future__ import annotations

import json
import sys


def row(label: str, path: str) -> str:
    doc = json.load(open(path))
    w = doc["worlds"]
    n = len(w)
    asc = [r["ascended"] for r in w if r["ascended"] is not None]
    desc = [r["descended"] for r in w if r["descended"] is not None]
    s = doc["summary"]
    sets = sum(sum(r["safety"]["sets"].values()) for r in w if "safety" in r)
    return (f"| {label} | **{sum(r['traversed'] for r in w)}/{n}** | {sum(r['fell'] for r in w)} | "
            f"{sum(r['stalled'] for r in w)} | {sum(asc)}/{len(asc)} | {sum(desc)}/{len(desc)} | "
            f"{100 * s['edge_distance_p01_m']:.1f} cm | {sets} |")


if __name__ == "__main__":
    print("| policy (demonstrations) | traversed | falls | stalls | ascended | descended | edge distance p01 | sets |")
    print("|---|---|---|---|---|---|---|---|")
    for arg in sys.argv[1:]:
        label, _, path = arg.partition("=")
        print(row(label, path))
