"""Bag figures for `gail-footstep bench` (group "bags"), from a bag recorded through the ROS graph.

`gail-footstep record --via ros` (the default path: sim_node in lockstep, mapper, controller,
expert, demo_recorder; record's default topics (no /scan), maps at 1 Hz, zstd chunks) on the smoke
suite's up-and-down world (3 steps up, 3 down), capped at BENCH_SIM_S of sim time after the
controller is ready: a full ROS episode (about 150-250 s of sim, 5-10 min of wall time on a loaded 2-core
machine) is too long
for a benchmark group. The graph's processes run on every core (the bench pins itself to one core;
the pin is lifted while the graph runs, a 5-process graph on one core measures the pin).

- bag_mb_per_sim_min: the ROS bag's size per minute of sim time (t = 0 to its last message);
- bag_mb_per_episode: bag_mb_per_sim_min x the sim length of the expert's full in-process episode
  on the same world (evaluation.inproc, no recording) / 60: the size a full ROS-recorded episode
  would have at the same rate (the rate is steady: maps and scans are most of it);
- record_wall_s_per_sim_s: wall seconds of the ROS recording per sim second (graph start-up and
  shutdown included, so a capped episode overstates the per-episode rate a little);
- bag_read_msgs_per_s: messages per second from that bag to the footstep arrays (read_bag +
  footstep_pairs; every message of the needed topics deserialised), median of 3, no cache.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

BENCH_SIM_S = 40.0


def _record_ros(out: Path, suite: str, world: str) -> dict:
    from gail_footstep.commands import record

    # Through record's own parser, so that every option it has gets its default.
    parser = argparse.ArgumentParser()
    record.add_arguments(parser)
    args = parser.parse_args(["--suite", suite, "--out", str(out), "--worlds", world, "--via", "ros",
                              "--max-sim-time", str(BENCH_SIM_S)])
    pinned = os.sched_getaffinity(0)
    os.sched_setaffinity(0, range(os.cpu_count() or 1))
    try:
        t0 = time.perf_counter()
        if record.run(args) != 0:
            raise RuntimeError("gail-footstep record --via ros failed")
        wall_s = time.perf_counter() - t0
    finally:
        os.sched_setaffinity(0, pinned)
    [ep] = json.loads((out / "manifest.json").read_text())["episodes"]
    if "error" in ep["outcome"]:
        raise RuntimeError(ep["outcome"]["error"])
    return {"bag": out / ep["bag"], "bytes": ep["bytes"], "wall_s": wall_s}


def bench_bags() -> dict[str, float]:
    from gail_footstep.data.bagread import read_bag
    from gail_footstep.data.extract import footstep_pairs
    from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc
    from sim_bridge.worlds.spec import load_suite, resolve_suite_path

    suite_path = str(resolve_suite_path("smoke.yaml"))
    world = load_suite(suite_path).worlds[0]
    full, _ = run_episode_inproc(world, EpisodeConfig(max_sim_time_s=600.0))
    with tempfile.TemporaryDirectory() as tmp:
        rec = _record_ros(Path(tmp) / "demos", suite_path, world.name)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            streams = read_bag(rec["bag"], "footstep")
            footstep_pairs(streams)
            times.append(time.perf_counter() - t0)
        from rosbags.rosbag2 import Reader

        with Reader(rec["bag"]) as r:
            bag_sim_s = r.end_time * 1e-9  # receive stamps are sim time (0 until the first /clock)
    mb = rec["bytes"] / 1e6
    per_min = mb / (bag_sim_s / 60.0)
    return {
        "bag_mb_per_sim_min": round(per_min, 3),
        "bag_mb_per_episode": round(per_min * float(full["sim_time_s"]) / 60.0, 2),
        "record_wall_s_per_sim_s": round(rec["wall_s"] / bag_sim_s, 3),
        "bag_read_msgs_per_s": round(streams.messages / statistics.median(times), 1),
    }
