"""Bag figures for `gail-footstep bench` (group "bags"):

- bag_mb_per_episode: size of the bag of one in-process expert episode (bags/inproc_record.py,
  default topics, maps at 1 Hz, zstd chunks) on the smoke suite's 5-step up-and-down world, capped
  at BENCH_SIM_S of sim time (the expert does not finish that world yet, see README);
- bag_mb_per_sim_min: the same bag per minute of sim time (size of a longer episode = this x its
  length);
- bag_read_msgs_per_s: messages per second from that bag to the footstep arrays (read_bag +
  footstep_pairs; every message of the needed topics deserialised), median of 3, no cache.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

BENCH_SIM_S = 40.0


def bench_bags() -> dict[str, float]:
    from gail_footstep.bags.inproc_record import RecordConfig, record_episode
    from gail_footstep.data.bagread import read_bag
    from gail_footstep.data.extract import footstep_pairs
    from sim_bridge.worlds.spec import load_suite, resolve_suite_path

    suite = load_suite(resolve_suite_path("smoke.yaml"))
    world = suite.worlds[0]
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "episode"
        record, counts = record_episode(world, bag, 0, {"suite": "smoke.yaml", "world": world.name}, RecordConfig(max_sim_time_s=BENCH_SIM_S))
        size_mb = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            streams = read_bag(bag, "footstep")
            footstep_pairs(streams)
            times.append(time.perf_counter() - t0)
    sim_min = float(record["sim_time_s"]) / 60.0
    return {
        "bag_mb_per_episode": round(size_mb, 3),
        "bag_mb_per_sim_min": round(size_mb / sim_min, 3),
        "bag_read_msgs_per_s": round(streams.messages / statistics.median(times), 1),
    }
