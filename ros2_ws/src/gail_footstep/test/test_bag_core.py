"""BagRecorder and repair_bag without ROS: round trips of every recorded type, a killed writer."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from gail_footstep.bags.recorder import SIDECAR, BagRecorder, RecorderConfig
from gail_footstep.bags.repair import BagRepairError, repair_bag

TS = get_typestore(Stores.ROS2_JAZZY)
TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/contact_forces/LF": "geometry_msgs/msg/WrenchStamped",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/elevation_map": "sensor_msgs/msg/PointCloud2",
    "/footstep_plan": "geometry_msgs/msg/PoseArray",
    "/gait_status": "std_msgs/msg/String",
    "/clock": "rosgraph_msgs/msg/Clock",
}
META = {"suite": "worlds/train.yaml", "world": "up_down_a", "seed": 3}


def custom_data(bag) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


def sample_messages(i: int) -> dict[str, bytes]:
    """One CDR message per type with values depending on i (rosbags' own serialisation)."""
    m = TS.types
    T = m["builtin_interfaces/msg/Time"](sec=i, nanosec=5 * i)
    hdr = m["std_msgs/msg/Header"](stamp=T, frame_id="odom")
    v = lambda x, y, z: m["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)  # noqa: E731
    pt = lambda x: m["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0)  # noqa: E731
    quat = m["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    pose = m["geometry_msgs/msg/Pose"](position=pt(0.1 * i), orientation=quat)
    cov = np.zeros(36)
    tw = m["geometry_msgs/msg/Twist"](linear=v(0, 0, 0), angular=v(0, 0, 0))
    fields = [m["sensor_msgs/msg/PointField"](name=n, offset=4 * k, datatype=7, count=1) for k, n in enumerate("xyz")]
    msgs = {
        "/joint_states": m["sensor_msgs/msg/JointState"](
            header=hdr, name=["a", "b"], position=np.array([i, 2.0 * i]), velocity=np.zeros(2), effort=np.zeros(0)
        ),
        "/contact_forces/LF": m["geometry_msgs/msg/WrenchStamped"](
            header=hdr, wrench=m["geometry_msgs/msg/Wrench"](force=v(0, 0, float(i)), torque=v(0, 0, 0))
        ),
        "/scan": m["sensor_msgs/msg/LaserScan"](
            header=hdr,
            angle_min=-2.0,
            angle_max=2.0,
            angle_increment=0.5,
            time_increment=0.0,
            scan_time=0.025,
            range_min=0.1,
            range_max=30.0,
            ranges=np.full(9, float(i), np.float32),
            intensities=np.zeros(0, np.float32),
        ),
        "/odom": m["nav_msgs/msg/Odometry"](
            header=hdr,
            child_frame_id="base",
            pose=m["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=m["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=cov),
        ),
        "/elevation_map": m["sensor_msgs/msg/PointCloud2"](
            header=hdr,
            height=2,
            width=2,
            fields=fields,
            is_bigendian=False,
            point_step=12,
            row_step=24,
            data=np.arange(48, dtype=np.uint8) + i,
            is_dense=True,
        ),
        "/footstep_plan": m["geometry_msgs/msg/PoseArray"](header=hdr, poses=[pose, pose]),
        "/gait_status": m["std_msgs/msg/String"](data=f"set {i}"),
        "/clock": m["rosgraph_msgs/msg/Clock"](clock=T),
    }
    return {t: bytes(TS.serialize_cdr(msg, TYPES[t])) for t, msg in msgs.items()}


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_every_type_round_trips_and_independent_reader_decodes(tmp_path, compression):
    bag = tmp_path / "bag"
    rec = BagRecorder(bag, dict(TYPES), META, RecorderConfig(compression=compression))
    for i in range(5):
        for topic, raw in sample_messages(i).items():
            rec.write(topic, 1_000_000 * i, raw)
    rec.close()
    # rosbags reads back the same bytes, types and metadata.
    with Reader(bag) as r:
        got = [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]
    assert len(got) == 40
    assert custom_data(bag) == {k: str(v) for k, v in META.items()}
    for topic, msgtype, t, raw in got:
        assert msgtype == TYPES[topic] and raw == sample_messages(t // 1_000_000)[topic]
    # The independent reader (mcap + mcap-ros2-support) decodes every recorded type.
    seen = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for schema, channel, message, decoded in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            seen.setdefault(channel.topic, []).append(decoded)
            assert schema.name == TYPES[channel.topic]
    assert {t: len(v) for t, v in seen.items()} == {t: 5 for t in TYPES}
    assert seen["/contact_forces/LF"][3].wrench.force.z == 3.0
    assert list(seen["/joint_states"][2].position) == [2.0, 4.0]
    assert seen["/odom"][4].pose.pose.position.x == pytest.approx(0.4)
    assert bytes(seen["/elevation_map"][1].data) == bytes(np.arange(48, dtype=np.uint8) + 1)
    assert seen["/gait_status"][2].data == "set 2" and seen["/clock"][4].clock.sec == 4
    assert len(seen["/footstep_plan"][0].poses) == 2 and seen["/scan"][3].ranges[0] == 3.0
    side = yaml.safe_load((bag / SIDECAR).read_text())
    assert side["complete"] and side["metadata"] == META and side["message_counts"]["/odom"] == 5


def test_killed_writer_is_repaired_keeping_every_flushed_message(tmp_path):
    bag = tmp_path / "bag"
    rec = BagRecorder(bag, dict(TYPES), META, RecorderConfig(flush_period_s=1e6))
    for i in range(20):
        for topic, raw in sample_messages(i).items():
            rec.write(topic, 1_000_000 * i, raw)
    rec.flush()
    killed = tmp_path / "killed"
    shutil.copytree(bag, killed)  # the files as a SIGKILL right after the flush leaves them
    for topic, raw in sample_messages(99).items():  # written after the flush: may be lost
        rec.write(topic, 99_000_000, raw)
    rec.close()
    # Append half a record's worth of junk: an incomplete tail must be dropped, not fail the repair.
    mcap_file = next(killed.glob("*.mcap"))
    with open(mcap_file, "ab") as f:
        f.write(b"\x05" + b"\x00" * 7)
    assert not (killed / "metadata.yaml").exists()
    with pytest.raises(Exception):
        Reader(killed).open()
    report = repair_bag(killed)
    assert report.repaired and report.messages == 160 and report.truncated_bytes > 0
    with Reader(killed) as r:
        counts = {}
        for c, t, raw in r.messages():
            counts[c.topic] = counts.get(c.topic, 0) + 1
            assert bytes(raw) == sample_messages(t // 1_000_000)[c.topic]
    assert custom_data(killed) == {k: str(v) for k, v in META.items()}
    assert counts == {t: 20 for t in TYPES}
    assert report.backup.exists()
    assert not repair_bag(killed).repaired  # complete now: nothing to do


def test_repair_refuses_what_holds_nothing(tmp_path):
    with pytest.raises(BagRepairError, match="not a directory"):
        repair_bag(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagRepairError, match="no .mcap file"):
        repair_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagRepairError, match="no complete MCAP channel"):
        repair_bag(tmp_path / "junk")


def test_recorder_refuses_to_overwrite_and_unknown_types(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(FileExistsError):
        BagRecorder(tmp_path / "exists", {"/a": "std_msgs/msg/String"})
    with pytest.raises(ValueError, match="not in the ROS2_JAZZY typestore"):
        BagRecorder(tmp_path / "new", {"/a": "my_msgs/msg/Nope"})
    with pytest.raises(ValueError, match="compression"):
        RecorderConfig(compression="gzip")
