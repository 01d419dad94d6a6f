"""System test: `gail-footstep record` (default --via ros) records one short expert episode through
the ROS graph (sim_node in lockstep, elevation_mapping_node, swing_controller_node,
expert_planner_node, demo_recorder as processes), and `gail-footstep dataset` turns it into pairs.

A 2-step up world, capped at 24 s of sim time after the controller is ready (a few sets of steps;
the episode does not traverse, so it is marked failed and the dataset needs --include-failed).
Checks (with --scan): the manifest; every default topic of demo_recorder in the bag; the bag starts at the
first physics step and
the simulator's streams are gapless (sim_node stamps every output on a fixed schedule, so a count
equal to last stamp / period means nothing it published was lost); every touchdown and completed
set the controller reported on /gait_status is in the bag; one /footstep_plan per set started (or
refused); the footstep pairs are the controller's sets: one per set_complete (and the survey's
end) but the last, at the times /gait_status reported.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from gail_footstep.cli import main as cli_main
from gail_footstep.nodes.demo_recorder import DEFAULT_TOPICS

pytestmark = pytest.mark.system
TS = get_typestore(Stores.ROS2_JAZZY)
SUITE = """\
suite: up2
description: one 2-step up-only world for the record system test
worlds:
  - name: up2
    width: 1.5
    seed: 0
    segments:
      - flat: 1.6
      - stairs: {steps: 2, rise: 0.12, tread: 0.3}
      - flat: 1.0
    start: {x: 1.0, y: 0.0, yaw: 0.0}
"""
SEED = 7
PERIODS_NS = {"/clock": 5_000_000, "/joint_states": 10_000_000, "/odom": 10_000_000, "/scan": 25_000_000,
              **{f"/contact_forces/{leg}": 10_000_000 for leg in ("LF", "RF", "LH", "RH")}}


def read_all(bag):
    """topic -> list of (bag time ns, decoded message)."""
    out: dict[str, list] = {}
    with Reader(bag) as r:
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, TS.deserialize_cdr(raw, c.msgtype)))
    return out


def _stamp_ns(topic, msg) -> int:
    s = msg.clock if topic == "/clock" else msg.header.stamp
    return s.sec * 1_000_000_000 + s.nanosec


def test_record_one_episode_through_the_graph_then_dataset(tmp_path):
    suite = tmp_path / "up2.yaml"
    suite.write_text(SUITE)
    out = tmp_path / "demos"
    wall0 = time.perf_counter()
    assert (
        cli_main(
            ["record", "--suite", str(suite), "--out", str(out), "--seed", str(SEED), "--max-sim-time", "24", "--scan"]
        )
        == 0
    )
    wall_record = time.perf_counter() - wall0

    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["via"] == "ros" and manifest["suite"] == str(suite) and manifest["map_rate_hz"] == 1.0
    [ep] = manifest["episodes"]
    assert (ep["world"], ep["episode"], ep["seed"], ep["bag"]) == ("up2", 0, SEED, f"up2/ep000_seed{SEED}")
    outcome = ep["outcome"]
    assert "error" not in outcome, outcome
    assert ep["ok"] is False and outcome["traversed"] is False and outcome["fell"] is False  # capped, not fallen
    assert 23.9 <= outcome["sim_time_s"] <= 30.0  # the graph stops a little after the cap (wall-time polling)
    # The recorder matched every publisher before sim_node's first step (the start gate).
    assert outcome["bag_first_clock_s"] == 0.005 and outcome["bag_starts_at_first_step"] is True
    # ... because every node of the gate announced, not because the gate timed out (30 s).
    [sim_log] = (out / "logs" / ep["bag"]).glob("sim_node_*.log")
    sim_text = sim_log.read_text()
    assert "starting anyway" not in sim_text and "/recorder_ready: 'ready" in sim_text, sim_text[-2000:]
    bag = out / ep["bag"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"] == {"suite": str(suite), "world": "up2", "seed": str(SEED), "demonstrator": "expert"}
    assert ep["bytes"] == sum(f.stat().st_size for f in bag.rglob("*") if f.is_file())

    msgs = read_all(bag)
    counts = {t: len(v) for t, v in msgs.items()}
    assert ep["message_counts"] == counts
    assert set(DEFAULT_TOPICS) <= set(counts) and all(counts[t] > 0 for t in DEFAULT_TOPICS), counts

    # The simulator's streams: from the first physics step on, gapless, up to the end of /clock.
    last_clock = _stamp_ns("/clock", msgs["/clock"][-1][1])
    for topic, period in PERIODS_NS.items():
        t = np.array([_stamp_ns(topic, m) for _, m in msgs[topic]])
        assert t[0] == period, (topic, t[0])  # the first one sim_node published
        assert np.all(np.diff(t) == period), (topic, np.unique(np.diff(t))[:10])
        # sim_node publishes /clock first in a chunk: stopped right after it, the chunk's other outputs are unsent.
        assert last_clock - t[-1] <= period, (topic, t[-1], last_clock)

    # /gait_status: every touchdown and set completion the controller counted is in the bag.
    status = [json.loads(m.data) for _, m in msgs["/gait_status"]]
    events = [e for s in status for e in s["events"]]
    last = status[-1]
    assert sum(e["event"] == "touchdown" for e in events) == last["touchdowns"] >= 8
    assert sum(e["event"] == "set_complete" for e in events) == last["completed_sets"] >= 3
    # /footstep_plan: one per set the controller started or refused (+1 if one was in flight at the end).
    sets_seen = last["set_index"] + 1 + last["plans_refused"]
    assert counts["/footstep_plan"] - sets_seen in (0, 1), (counts["/footstep_plan"], last)
    # /elevation_map at most 1 Hz of scan time (the mapper's publish_rate_hz set by record). The
    # mapper is not in lockstep: while it is busy (its first scans) sim_node runs on, and the maps
    # of those seconds are skipped (measured: 21 maps in 24.06 s, a 3.3 s gap after the first).
    t_map = np.array([_stamp_ns("/elevation_map", m) for _, m in msgs["/elevation_map"]]) * 1e-9
    seconds = last_clock * 1e-9
    assert np.all(np.diff(t_map) >= 1.0 - 1e-6), np.diff(t_map)
    assert 0.5 * seconds <= len(t_map) <= seconds + 1.0, (len(t_map), seconds)
    assert msgs["/elevation_map"][0][1].height == 200 and msgs["/elevation_map"][0][1].width == 200

    npz = tmp_path / "demos.npz"
    assert cli_main(["dataset", "--bags", str(out), "--out", str(npz), "--include-failed", "--no-cache"]) == 0
    with np.load(npz) as d:
        n_pairs = len(d["action"])
        assert d["feet"].shape == (n_pairs, 8) and d["map_elevation"].shape[1:] == (200, 200)
    # The dataset's sets are the controller's (the bag has /gait_status): one boundary at the
    # survey's end and one per set_complete, a pair between consecutive boundaries with a map at
    # or before the first (the mapper's first map may come after the survey's end).
    with np.load(npz) as d:
        assert d["bag_set_rule"].tolist() == ["gait_status"]
        t_pairs = d["t_s"]
    t_bounds = sorted(
        [e["t"] for e in events if e["event"] == "survey_done"]
        + [e["t"] for e in events if e["event"] == "set_complete"]
    )
    assert len(t_bounds) == last["completed_sets"] + 1
    expected = [t for t in t_bounds[:-1] if t >= t_map[0] - 1e-6]
    np.testing.assert_allclose(t_pairs, expected, atol=1e-6)
    assert n_pairs == len(expected) >= last["completed_sets"] - 1, (n_pairs, t_bounds, t_map[0])
    print(
        f"record {wall_record:.1f} s wall for {outcome['sim_time_s']} s of sim (from ready), "
        f"{ep['bytes'] / 1e6:.2f} MB; "
        f"{n_pairs} pairs, counts {counts}"
    )
