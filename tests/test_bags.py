"""System tests: demo_recorder as its own process, recording a load publisher and sim_node."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from gail_footstep.cli import main as cli_main
from sim_bridge.processes import wait_for
from gail_footstep.nodes.demo_recorder import DEFAULT_TOPICS

pytestmark = pytest.mark.system
TS = get_typestore(Stores.ROS2_JAZZY)
PUBLISHER = Path(__file__).parent / "helpers" / "bag_load_publisher.py"
META = {"suite": "test.yaml", "world": "up00_r160t277s3", "seed": 5}


def bag_counts(bag: Path) -> dict[str, int]:
    with Reader(bag) as r:
        return {t: info.msgcount for t, info in r.topics.items()}


def with_silent_topics(published: dict[str, int]) -> dict[str, int]:
    """The recorder subscribes every default topic at start: those nobody published are in the bag
    with 0 messages."""
    return {**dict.fromkeys(DEFAULT_TOPICS, 0), **published}


def stored(demonstrator: str = "expert") -> dict:
    """The metadata a recorder started with META stores: META, and who demonstrated (its default
    "expert", or the demonstrator parameter)."""
    return {**{k: str(v) for k, v in META.items()}, "demonstrator": demonstrator}


def custom_data(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


def recorder(start_node, out: Path, **params):
    return start_node("gail_footstep", "demo_recorder", params={"out": str(out), **META, **params})


def publish(count: int) -> dict[str, int]:
    """Run the load publisher to completion; its own counts of what it published."""
    proc = subprocess.run([sys.executable, str(PUBLISHER), str(count)], capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts = json.loads(proc.stdout.strip().splitlines()[-1])
    assert counts.pop("_all_acked") == 1, "the recorder did not acknowledge every sample within 20 s"
    return counts


def test_nothing_lost_under_load_and_sigint_closes(start_node, tmp_path):
    bag = tmp_path / "load"
    rec = recorder(start_node, bag)
    published = publish(1500)  # 8 topics x 1500 messages, as fast as one process publishes
    time.sleep(0.5)
    assert rec.stop() in (0, -2, 130), rec.output()[-2000:]
    assert (bag / "metadata.yaml").exists()
    assert bag_counts(bag) == with_silent_topics(published), rec.output()[-2000:]
    assert custom_data(bag) == stored()
    # The independent reader (mcap + mcap-ros2-support) decodes every recorded type.
    decoded = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for schema, channel, _message, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            decoded.setdefault(schema.name, msg)
    assert set(decoded) == {
        "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped", "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/LaserScan", "sensor_msgs/msg/PointCloud2", "geometry_msgs/msg/PoseArray",
        "std_msgs/msg/String", "rosgraph_msgs/msg/Clock",
    }
    assert (
        len(decoded["sensor_msgs/msg/LaserScan"].ranges) == 1081 and decoded["sensor_msgs/msg/PointCloud2"].width == 20
    )


def test_sigkill_then_repair_keeps_everything_before_the_kill(start_node, tmp_path):
    bag = tmp_path / "killed"
    rec = recorder(start_node, bag, flush_period_s=0.3, demonstrator="human")
    published = publish(600)
    time.sleep(1.0)  # > flush period after the last acknowledged message: all of it is on disk
    os.killpg(rec.proc.pid, signal.SIGKILL)
    rec.proc.wait(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    assert cli_main(["bag", "repair", str(bag)]) == 0
    assert bag_counts(bag) == with_silent_topics(published)
    assert custom_data(bag) == stored("human")


def test_sigkill_while_topics_flow_loses_at_most_one_flush_period(start_node, tmp_path):
    """8 topics at 200 messages per second each (twice the graph's fastest state topics; /scan and
    /elevation_map far above theirs); the recorder (flush_period_s 0.3) SIGKILLed 3 s in, while
    they flow. `bag repair` recovers a gapless prefix of every topic, and what it lost, the
    messages published before the kill and not recovered, spans at most one flush period plus
    0.3 s for the messages in transit (the kill comes right after a progress line, so the count
    published before it is exact). At 1000 messages per
    second per topic the recorder falls behind on a loaded 2-core machine, and the messages still
    in transit when it dies (1.1 s of them in one run) are lost too."""
    rate_hz, flush_s = 200.0, 0.3
    bag = tmp_path / "killed_flowing"
    rec = recorder(start_node, bag, flush_period_s=flush_s)
    pub = subprocess.Popen([sys.executable, str(PUBLISHER), "2000", str(rate_hz)], stdout=subprocess.PIPE, text=True)
    progress: list[tuple[int, float]] = []
    try:
        for line in pub.stdout:
            body = json.loads(line)
            if "i" in body:
                progress.append((body["i"], body["t"]))
                if body["i"] >= 600:
                    break
        t_kill = time.monotonic()
        os.killpg(rec.proc.pid, signal.SIGKILL)
        rec.proc.wait(timeout=10)
    finally:
        pub.kill()
        pub.wait(10)
    assert progress and progress[-1][0] >= 600, "the publisher never reached 3 s of messages"
    assert cli_main(["bag", "repair", str(bag)]) == 0
    counts = bag_counts(bag)
    published = max(i for i, t in progress if t <= t_kill) + 1  # message indices 0..i went out
    for topic in ("/clock", "/joint_states", "/odom", "/scan"):
        stamps = _stamps(bag, topic)
        n = len(stamps)
        assert n > 0 and np.array_equal(stamps, np.arange(n) * 5_000_000), f"{topic}: not a gapless prefix"
        lost_s = (published - n) / rate_hz
        print(f"{topic}: {published} published before the kill, {n} recovered, {published - n} lost ({lost_s:.3f} s)")
        assert lost_s <= flush_s + 0.3, f"{topic}: lost {published - n} messages ({lost_s:.3f} s)"
    assert counts["/joint_states"] > 300  # the recorder had been recording


def _stamps(bag: Path, topic: str) -> np.ndarray:
    out = []
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == topic]
        for c, _t, raw in r.messages(connections=conns):
            m = TS.deserialize_cdr(raw, c.msgtype)
            s = m.clock if topic == "/clock" else m.header.stamp
            out.append(s.sec * 1_000_000_000 + s.nanosec)
    return np.asarray(out)


def test_sim_node_as_fast_as_it_goes_sigterm_mid_episode(start_node, tmp_path):
    """Every message sim_node published between the recorder's first and last of a topic is in the
    bag: the stamps are gapless at the topic's period (sim_node stamps each output with sim time
    on a fixed schedule). The recorder is stopped by SIGTERM while the simulation still runs."""
    bag = tmp_path / "sim"
    sim_topics = ["/clock", "/joint_states", "/odom", "/scan"] + [
        f"/contact_forces/{leg}" for leg in ("LF", "RF", "LH", "RH")
    ]
    rec = recorder(start_node, bag, topics=str(sim_topics))
    # The start gate: sim_node steps only once the recorder has matched all of its publishers.
    sim = start_node(
        "sim_bridge",
        "sim_node",
        params={
            "real_time_factor": 0.0,
            "laser_enabled": True,
            "suite": "test.yaml",
            "world": META["world"],
            "start_gate_topic": "/recorder_ready",
        },
    )
    assert wait_for(
        lambda: (bag / "recording.yaml").exists() and "/scan" in (bag / "recording.yaml").read_text(), 60
    ), rec.output()
    time.sleep(4.0)
    assert sim.alive()
    os.killpg(rec.proc.pid, signal.SIGTERM)
    rec.proc.wait(timeout=20)
    assert (bag / "metadata.yaml").exists(), rec.output()[-2000:]
    assert custom_data(bag) == stored()
    assert yaml.safe_load((bag / "recording.yaml").read_text())["complete"] is True
    periods_ns = {
        "/clock": 5_000_000,
        "/joint_states": 10_000_000,
        "/odom": 10_000_000,
        "/contact_forces/RH": 10_000_000,
        "/scan": 25_000_000,
    }
    for topic, period in periods_ns.items():
        t = _stamps(bag, topic)
        assert len(t) > 50, (topic, len(t))
        gaps = np.diff(t)
        # A gap would show as a multiple of the period; allow 1 us for float -> ns rounding.
        # Known cause when this fails under CPU contention: sim_node's publishers keep only 10 samples
        # (KEEP_LAST 10), so a sample the DDS transport dropped on the way to a lagging recorder is
        # gone before the reliable repair asks for it; the publishers need a deep history.
        assert np.all(np.abs(gaps - period) <= 1_000), (topic, np.unique(gaps)[:10])
    # The recorder subscribed before sim_node existed and sim_node waited for its "ready": the bag
    # starts at the first physics step.
    assert _stamps(bag, "/clock")[0] == 5_000_000 and _stamps(bag, "/joint_states")[0] == 10_000_000
    sim_s = (_stamps(bag, "/clock")[-1] - _stamps(bag, "/clock")[0]) * 1e-9
    print(f"recorded {sim_s:.1f} s of sim time in ~4 s of wall time")
