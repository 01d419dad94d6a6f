"""`gail-footstep bench --only scaling`: demonstrations per hour at 1 and 2 workers, in processes and
on Ray, and the time 30,000 demonstration pairs would take.

The same expert episodes (`collect`, in-process physics: the path the shipped policies' data took;
the first N_WORLDS worlds of worlds/train.yaml, EPISODES each)
run three ways: one process (--jobs 1), two spawned processes (--jobs 2), and two Ray tasks on a
local Ray instance (--ray --jobs 2, its start-up included). Figures, per way W in jobs1, jobs2, ray2:

    scaling_<W>_episodes_per_hour   episodes / wall hours of the whole command
    scaling_<W>_pairs_per_hour      labelled states (sets) / wall hours
    scaling_pairs_per_episode       sets per episode (the same in every way: same seeds)
    scaling_efficiency_2            jobs2 pairs per hour / (2 x jobs1's): 1 = linear
    scaling_hours_30k_pairs_N<n>    30,000 pairs / (n x jobs1's pairs per hour x efficiency^(log2 n)),
                                    n = 1, 2, 8, 32: a projection for n workers of one core each,
                                    losing what 1 -> 2 lost at every doubling; only n = 1 and 2 are measured

The bench process's one-core affinity is lifted here: the workers share every core, as in use.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time

N_WORLDS = 2
"""The first worlds of worlds/train.yaml the bench runs (there: one flight up, one down)."""
EPISODES = 2
"""Episodes per world: 4 episodes in all, an even share for 2 workers."""


def _collect(out: str, extra: list[str]) -> tuple[float, int, int]:
    import argparse

    from gail_footstep.commands import collect
    from sim_bridge.worlds.spec import resolve_suite_path

    from sim_bridge.worlds.spec import load_suite

    suite = resolve_suite_path("train.yaml")
    worlds = list(load_suite(suite).names[:N_WORLDS])
    argv = ["--suite", str(suite), "--out", out, "--episodes", str(EPISODES),
            "--seed", "7", "--random-start", "--max-sim-time", "200", "--worlds", *worlds, *extra]
    parser = argparse.ArgumentParser(prog="gail-footstep collect")
    collect.add_arguments(parser)
    t0 = time.perf_counter()
    if collect.run(parser.parse_args(argv)) != 0:
        raise RuntimeError(f"gail-footstep collect {' '.join(argv)} failed")
    wall = time.perf_counter() - t0
    log = json.load(open(os.path.join(out, "collect.json")))
    episodes = list(log["episodes"].values())
    return wall, len(episodes), sum(int(e["sets"]) for e in episodes)


def bench_scaling() -> dict[str, float]:
    try:
        affinity = os.sched_getaffinity(0)
        os.sched_setaffinity(0, range(os.cpu_count() or 1))
    except (AttributeError, OSError):
        affinity = None
    out: dict[str, float] = {}
    try:
        with tempfile.TemporaryDirectory(prefix="gail_footstep_scaling_") as tmp:
            sets = {}
            for way, extra in (("jobs1", ["--jobs", "1"]), ("jobs2", ["--jobs", "2"]),
                               ("ray2", ["--jobs", "2", "--ray"])):
                wall, episodes, n_sets = _collect(os.path.join(tmp, way), extra)
                out[f"scaling_{way}_episodes_per_hour"] = episodes / wall * 3600.0
                out[f"scaling_{way}_pairs_per_hour"] = n_sets / wall * 3600.0
                out[f"scaling_{way}_wall_s"] = wall
                sets[way] = n_sets
                print(f"[bench] scaling {way}: {episodes} episodes, {n_sets} sets in {wall:.1f} s", flush=True)
            out["scaling_pairs_per_episode"] = sets["jobs1"] / (N_WORLDS * EPISODES)
    finally:
        if affinity is not None:
            os.sched_setaffinity(0, affinity)
    one = out["scaling_jobs1_pairs_per_hour"]
    eff = out["scaling_jobs2_pairs_per_hour"] / (2.0 * one)
    out["scaling_efficiency_2"] = eff
    for n in (1, 2, 8, 32):
        out[f"scaling_hours_30k_pairs_N{n}"] = 30000.0 / (n * one * eff ** math.log2(n))
    return out
