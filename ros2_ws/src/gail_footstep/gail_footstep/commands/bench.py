"""`gail-footstep bench`: speed and memory figures as one flat JSON object.

Each figure group is a function `() -> dict[str, float]` named by "module:function" below and
imported only when it runs, so a package's benchmark lives next to its code. Benchmarks run one
thing at a time on one core (torch and BLAS threads are pinned to 1) and report medians.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time

# Order matters only for the printout. Each entry: (group name, "module:function").
GROUPS: list[tuple[str, str]] = [
    ("sim", "sim_bridge.bench:bench_sim_core"),
    ("sim_node", "sim_bridge.bench:bench_sim_node"),
    ("laser", "sim_bridge.bench:bench_laser"),
    ("map", "elevation_map.bench:bench_map_core"),
    ("map_node", "elevation_map.bench:bench_map_node"),
    ("bags", "gail_footstep.commands.bench_bags:bench_bags"),
    ("learning", "gail_footstep.learning.bench:bench_learning"),
    ("graph", "gail_footstep.commands.bench_graph:bench_graph"),
    ("scaling", "gail_footstep.commands.bench_scaling:bench_scaling"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", help="write the figures to FILE (one flat JSON object)")
    parser.add_argument(
        "--only", metavar="GROUP", action="append", choices=[g for g, _ in GROUPS], help="run only these groups"
    )


def _pin_one_core() -> None:
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass


def run(args: argparse.Namespace) -> int:
    _pin_one_core()
    figures: dict[str, float] = {}
    failed = []
    for group, target in GROUPS:
        if args.only and group not in args.only:
            continue
        module_name, func_name = target.split(":")
        t0 = time.perf_counter()
        try:
            result = getattr(importlib.import_module(module_name), func_name)()
        except Exception as exc:  # a broken group must not hide the others' figures
            print(f"[bench] {group}: FAILED: {type(exc).__name__}: {exc}", file=sys.stderr)
            failed.append(group)
            continue
        for key, value in result.items():
            print(f"[bench] {key:28s} {value:12.4g}   ({group}, {time.perf_counter() - t0:.1f} s)")
        figures.update(result)
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=2, sort_keys=True)
        print(f"[bench] wrote {args.json}")
    return 1 if failed else 0
