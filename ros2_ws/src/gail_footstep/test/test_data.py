"""Dataset extraction from bags against hand-computed pairs (bags from an independent writer)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

import synthetic_bags as sb
from gail_footstep.bags.recorder import BagRecorder, RecorderConfig
from gail_footstep.commands import dataset as dataset_cmd
from gail_footstep.data import dataset as ds
from gail_footstep.data.bagread import BagError, read_bag
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B

Q = np.asarray(ANYMAL_B.nominal_joint_positions(), dtype=float)


@pytest.fixture(scope="module")
def footstep_mcap(tmp_path_factory):
    path = tmp_path_factory.mktemp("fs") / "episode.mcap"
    sb.footstep_bag(path, Q)
    return path


def _expected_actions():
    # Per pair, per leg (LF RF LH RH): the time between the leg's footholds in set k and k+1;
    # the base (and so every stance foot) moves at V_BASE, so the displacement is V_BASE * dt.
    dt = np.array([[3.3 - 1.2, 4.5 - 2.2, 3.1 - 0.7, 3.7 - 1.7], [5.4 - 3.3, 6.2 - 4.5, 5.0 - 3.1, 5.8 - 3.7]])
    act = np.zeros((2, 4, 2))
    act[..., 0] = dt * sb.V_BASE[0]
    act[..., 1] = dt * sb.V_BASE[2]
    return act.reshape(2, 8)


def test_a_touchdown_needs_the_foot_to_have_moved(footstep_mcap):
    """min_step_m / min_lift_m: every swing of the synthetic bag lasts 0.3 s with the foot carried by the base at
    V_BASE, so it moves 0.3 |V_BASE| = 0.030150 m between lift-off and touchdown; a threshold just
    above drops all 13 steps (a stance foot unloaded and reloaded in place is not a step), just below
    keeps them."""
    from gail_footstep.data.extract import ExtractConfig, steps_and_sets

    streams = read_bag(footstep_mcap, "footstep")
    moved_m = 0.3 * np.linalg.norm(sb.V_BASE)
    n_kept, sets_kept, _ = steps_and_sets(streams, ExtractConfig(min_step_m=moved_m - 1e-4))
    n_dropped, sets_dropped, _ = steps_and_sets(streams, ExtractConfig(min_step_m=moved_m + 1e-4))
    assert (n_kept, len(sets_kept), n_dropped, len(sets_dropped)) == (13, 3, 0, 0)
    # ... or to have risen: the feet rise with the base at V_BASE z = 0.01 m/s, by 0.0029 m at the
    # last joint state of a swing (0.29 s after lift-off).
    rise_m = 0.29 * sb.V_BASE[2]
    n_lift, _, _ = steps_and_sets(streams, ExtractConfig(min_step_m=moved_m + 1e-4, min_lift_m=rise_m - 1e-4))
    n_low, _, _ = steps_and_sets(streams, ExtractConfig(min_step_m=moved_m + 1e-4, min_lift_m=rise_m + 1e-4))
    assert (n_lift, n_low) == (13, 0)
    with pytest.raises(ValueError, match="min_step_m"):
        ExtractConfig(min_step_m=-0.01)


def test_footstep_pairs_hand_computed(footstep_mcap, tmp_path):
    arrays, summary = ds.build_dataset([footstep_mcap], "footstep", cache_dir=None)
    assert (summary.bags, summary.steps, summary.sets, summary.pairs) == (1, 13, 3, 2)
    np.testing.assert_allclose(arrays["t_s"], [2.2, 4.5], atol=1e-9)
    np.testing.assert_array_equal(arrays["set_index"], [0, 1])
    np.testing.assert_allclose(arrays["action"], _expected_actions(), atol=1e-5)
    # State: feet relative to the base in odom axes (identity orientation) = FK of the constant q.
    p_base_feet = fk_all(Q)
    np.testing.assert_allclose(arrays["feet"], np.tile(p_base_feet[:, [0, 2]].reshape(8), (2, 1)), atol=1e-5)
    # The latest map at or before t_k: maps at 0.25 + k s with z = k -> k = 1 for 2.2 s, 4 for 4.5 s.
    assert arrays["map_elevation"].shape == (2, 200, 200) and arrays["map_elevation"].dtype == np.float32
    assert np.all(np.isnan(arrays["map_elevation"][:, :10])), "unknown cells must stay NaN"
    np.testing.assert_array_equal(arrays["map_elevation"][:, 10:, :].reshape(2, -1).max(axis=1), [1.0, 4.0])
    np.testing.assert_allclose(np.nanmax(arrays["map_variance"].reshape(2, -1), axis=1), [0.002, 0.005], rtol=1e-6)
    np.testing.assert_allclose(arrays["map_stamp_s"], [1.25, 4.25])
    np.testing.assert_allclose(arrays["map_centre_xy"], [[0.125, 0.0], [0.425, 0.0]], atol=1e-5)
    np.testing.assert_allclose(arrays["base_pose"][0], [0.22, 0.0, 0.522, 0, 0, 0, 1], atol=1e-6)
    F0 = sb.P0_BASE + np.outer([1.2, 2.2, 0.7, 1.7], sb.V_BASE) + p_base_feet
    np.testing.assert_allclose(arrays["footholds_odom"][0], F0, atol=1e-5)
    np.testing.assert_array_equal(arrays["episode"], [0, 0])
    np.testing.assert_array_equal(arrays["map_index"], [0, 1])


def test_footstep_pairs_from_the_controllers_sets(tmp_path):
    """With /gait_status the sets are the controller's: boundaries t_k at the survey's end (0.3 s)
    and at each set_complete (2.3, 3.4, 4.6, 6.3 s; repeated events count once). The state is at
    t_k; a leg's next foothold is its latest touchdown in (t_k, t_{k+1}], or its position at t_k
    when it did not step (kept: zero displacement). The feet ride on the base at V_BASE (constant
    joints), so a stepping leg's displacement is V_BASE (t_touchdown - t_k). Touchdowns (LF RF LH
    RH): (0.3, 2.3]: 1.2 2.2 0.7 1.7; (2.3, 3.4]: 3.3, kept, 3.1 (after 2.7), kept;
    (3.4, 4.6]: kept, 4.5, kept, 3.7; (4.6, 6.3]: 5.4 6.2 5.0 5.8."""
    from gail_footstep.data.extract import ExtractConfig

    path = tmp_path / "status.mcap"
    sb.footstep_bag(path, Q, status=True)
    arrays, summary = ds.build_dataset([path], "footstep", cache_dir=None)
    assert (summary.steps, summary.sets, summary.pairs, summary.set_rules) == (13, 5, 4, {"gait_status": 1})
    assert "sets from: gait_status (1 bags)" in summary.line("footstep")
    np.testing.assert_allclose(arrays["t_s"], [0.3, 2.3, 3.4, 4.6], atol=1e-9)
    dt = np.array([[0.9, 1.9, 0.4, 1.4], [1.0, 0.0, 0.8, 0.0], [0.0, 1.1, 0.0, 0.3], [0.8, 1.6, 0.4, 1.2]])
    expected = np.zeros((4, 4, 2))
    expected[..., 0] = dt * sb.V_BASE[0]
    expected[..., 1] = dt * sb.V_BASE[2]
    np.testing.assert_allclose(arrays["action"], expected.reshape(4, 8), atol=1e-5)
    p_base_feet = fk_all(Q)
    M1 = sb.P0_BASE + 2.3 * sb.V_BASE + p_base_feet  # every foot measured at 2.3 s
    np.testing.assert_allclose(arrays["footholds_odom"][1], M1, atol=1e-5)
    np.testing.assert_allclose(arrays["next_footholds_odom"][1], M1 + np.outer(dt[1], sb.V_BASE), atol=1e-5)
    # Maps at 0.25 + k s with z = k: the latest at or before 0.3, 2.3, 3.4, 4.6 s is k = 0, 2, 3, 4.
    np.testing.assert_array_equal(arrays["map_elevation"][:, 10:, :].reshape(4, -1).max(axis=1), [0.0, 2.0, 3.0, 4.0])
    assert arrays["bag_set_rule"].tolist() == ["gait_status"]
    # The contact rule on the same bag gives the touchdown pairs of the bag without /gait_status.
    by_td, s_td = ds.build_dataset([path], "footstep", ExtractConfig(sets_from="touchdowns"), cache_dir=None)
    assert (s_td.sets, s_td.pairs, s_td.set_rules) == (3, 2, {"touchdowns": 1})
    np.testing.assert_allclose(by_td["action"], _expected_actions(), atol=1e-5)


def test_sets_from_gait_status_needs_the_topic(footstep_mcap):
    from gail_footstep.data.extract import ExtractConfig

    arrays, summary = ds.build_dataset([footstep_mcap], "footstep", cache_dir=None)  # auto: no status -> touchdowns
    assert summary.set_rules == {"touchdowns": 1} and summary.pairs == 2
    with pytest.raises(ValueError, match="episode.mcap: sets_from='gait_status' but the bag has no /gait_status"):
        ds.build_dataset([footstep_mcap], "footstep", ExtractConfig(sets_from="gait_status"), cache_dir=None)
    with pytest.raises(ValueError, match="sets_from: must be one of"):
        ExtractConfig(sets_from="plans")


def test_footstep_feet_use_base_orientation(tmp_path):
    path = tmp_path / "yawed.mcap"
    sb.footstep_bag(path, Q, yaw_rad=np.pi / 2)
    arrays, _ = ds.build_dataset([path], "footstep", cache_dir=None)
    p = fk_all(Q)
    # Rz(90 deg): x_odom = -y_base, z unchanged; actions do not depend on the constant rotation.
    expected = np.stack([-p[:, 1], p[:, 2]], axis=1).reshape(8)
    np.testing.assert_allclose(arrays["feet"][0], expected, atol=1e-5)
    np.testing.assert_allclose(arrays["action"], _expected_actions(), atol=1e-5)


def test_pairs_before_the_first_map_are_skipped(tmp_path):
    path = tmp_path / "late_map.mcap"
    sb.footstep_bag(path, Q, first_map_s=3.0)  # no map before set 0 completes at 2.2 s
    arrays, summary = ds.build_dataset([path], "footstep", cache_dir=None)
    assert summary.pairs == 1 and summary.skipped_no_map == 1
    np.testing.assert_allclose(arrays["t_s"], [4.5], atol=1e-9)


def test_joint_pairs_hand_computed(tmp_path):
    path = tmp_path / "joints.mcap"
    sb.joint_bag(path, Q)
    arrays, summary = ds.build_dataset([path], "joint", cache_dir=None)
    t = np.array([0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9])
    assert summary.pairs == 7
    np.testing.assert_allclose(arrays["t_s"], t, atol=1e-9)
    assert arrays["joints"].shape == (7, 4, 12)
    expected = Q + sb.A_JOINTS * (t[:, None, None] + np.array([-0.3, -0.2, -0.1, 0.0])[None, :, None])
    np.testing.assert_allclose(arrays["joints"], expected, atol=1e-5)
    np.testing.assert_allclose(arrays["action"], np.tile(0.1 * sb.A_JOINTS, (7, 1)), atol=1e-5)
    np.testing.assert_array_equal(arrays["map_index"], [0, 0, 0, 1, 1, 1, 1])
    assert arrays["map_elevation"].shape == (2, 200, 200)


def _rewrite_with_recorder(src, dst, storage):
    """Same messages, our recorder (rosbags Writer) into a rosbag2 directory."""
    with Reader(src) as r:
        rec = BagRecorder(
            dst,
            {c.topic: c.msgtype for c in r.connections},
            {"suite": "s.yaml", "world": "w1", "seed": 7},
            RecorderConfig(storage=storage),
        )
        for conn, t, raw in r.messages():
            rec.write(conn.topic, t, raw)
        rec.close()


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_rosbag2_directories_give_the_same_pairs(footstep_mcap, tmp_path, storage):
    bag_dir = tmp_path / f"bag_{storage}"
    _rewrite_with_recorder(footstep_mcap, bag_dir, storage)
    a, _ = ds.build_dataset([footstep_mcap], "footstep", cache_dir=None)
    b, _ = ds.build_dataset([bag_dir], "footstep", cache_dir=None)
    np.testing.assert_array_equal(a["action"], b["action"])
    assert b["bag_world"].tolist() == ["w1"] and b["bag_seed"].tolist() == [7]


def test_cache_second_load_skips_reading(footstep_mcap, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    a, s1 = ds.build_dataset([footstep_mcap], "footstep", cache_dir=cache)
    assert s1.cached == 0 and len(list(cache.glob("*.npz"))) == 1

    def boom(*args, **kwargs):
        raise AssertionError("the bag was read again despite a cache entry")

    monkeypatch.setattr(ds, "read_bag", boom)
    b, s2 = ds.build_dataset([footstep_mcap], "footstep", cache_dir=cache)
    assert s2.cached == 1
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    # Other content (or other rules) -> another key.
    other = tmp_path / "other.mcap"
    sb.footstep_bag(other, Q, first_map_s=3.0)
    assert ds.cache_key(other, "footstep", ds.ExtractConfig()) != ds.cache_key(
        footstep_mcap, "footstep", ds.ExtractConfig()
    )
    assert ds.cache_key(footstep_mcap, "joint", ds.ExtractConfig()) != ds.cache_key(
        footstep_mcap, "footstep", ds.ExtractConfig()
    )


def _run_cmd(bags, out, mode="footstep"):
    args = argparse.Namespace(
        bags=[str(b) for b in bags], out=str(out), action=mode, cache_dir=None, no_cache=True, include_failed=False
    )
    return dataset_cmd.run(args)


def test_command_writes_npz_loadable_without_pickle(footstep_mcap, tmp_path, capsys):
    out = tmp_path / "d.npz"
    assert _run_cmd([footstep_mcap, footstep_mcap], out) == 0
    printed = capsys.readouterr().out
    assert "bags: 2" in printed and "pairs: 4" in printed and "steps: 26" in printed
    with np.load(out, allow_pickle=False) as z:
        assert z["action"].shape == (4, 8) and z["feet"].shape == (4, 8)
        np.testing.assert_array_equal(z["episode"], [0, 0, 1, 1])
        np.testing.assert_array_equal(z["map_index"], [0, 1, 2, 3])
        assert z["bag_paths"].dtype.kind == "U"


def _ros1(path):
    path.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 64)
    return path


def _wrong_type(path):
    """The footstep bag with /odom as a PoseStamped instead of an Odometry."""
    bag = sb.SyntheticBag()
    for i in range(651):
        t = i / 100
        bag.joint_state(t, Q)
        for leg in ("LF", "RF", "LH", "RH"):
            bag.contact(t, leg, 80.0)
        pose = {"position": {"x": 0.0, "y": 0.0, "z": 0.5}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
        bag.add(
            t,
            "/odom",
            "geometry_msgs/msg/PoseStamped",
            {"header": {"stamp": sb.stamp(t), "frame_id": "odom"}, "pose": pose},
        )
    bag.map(0.25, (0.0, 0.0), 0.0, 0.001)
    bag.write(path)
    return path


def _truncated(path, src):
    data = src.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _truncated_dir(tmp_path, src):
    d = tmp_path / "trunc_dir"
    _rewrite_with_recorder(src, d, "mcap")
    f = next(d.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    return d


def _patched_length(path, src, absurd: str):
    """src with one length field set to 2^62: the first message record's of an unchunked,
    uncompressed copy ("message"), or the first chunk's declared uncompressed size ("chunk")."""
    import struct

    from mcap.writer import CompressionType, Writer

    if absurd == "message":
        with open(path, "wb") as f:
            w = Writer(f, compression=CompressionType.NONE, use_chunking=False)
            w.start(profile="ros2", library="test")
            ids = {}
            for topic, msgtype in (("/joint_states", "sensor_msgs/msg/JointState"),
                                   ("/elevation_map", "sensor_msgs/msg/PointCloud2")):
                text = sb.TS.generate_msgdef(msgtype, ros_version=2)[0]
                ids[topic] = w.register_channel(topic, "cdr", w.register_schema(msgtype, "ros2msg", text.encode()))
            M = sb.TS.types["sensor_msgs/msg/JointState"]
            msg = M(header=sb.TS.types["std_msgs/msg/Header"](stamp=sb.TS.types["builtin_interfaces/msg/Time"](
                sec=0, nanosec=0), frame_id=""), name=["a"], position=np.zeros(1), velocity=np.zeros(0),
                effort=np.zeros(0))
            w.add_message(ids["/joint_states"], log_time=0, publish_time=0,
                          data=bytes(sb.TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
            w.finish()
        data, opcode, field = bytearray(path.read_bytes()), 0x05, 1
    else:
        data, opcode, field = bytearray(src.read_bytes()), 0x06, 9 + 16
    off = 8
    while data[off] != opcode:
        off += 9 + struct.unpack_from("<Q", data, off + 1)[0]
    struct.pack_into("<Q", data, off + field, 2**62)
    path.write_bytes(bytes(data))
    return path


def _killed_dir(tmp_path, src):
    d = tmp_path / "killed"
    _rewrite_with_recorder(src, d, "mcap")
    (d / "metadata.yaml").unlink()
    return d


@pytest.mark.parametrize(
    "case, words",
    [
        ("missing", "missing topic /odom"),
        ("wrong_type", "topic /odom has type geometry_msgs/msg/PoseStamped"),
        ("truncated", "truncated or corrupt"),
        ("truncated_dir", "truncated or corrupt"),
        ("absurd_message", "claims 4611686018427387904 bytes"),
        ("absurd_chunk", "declares 4611686018427387904 uncompressed bytes"),
        ("killed", "gail-footstep bag repair"),
        ("ros1", "ROS 1 bag"),
        ("ros1_dir", "ROS 1 .bag"),
        ("not_a_bag", "not a bag"),
        ("empty_dir", "empty directory"),
        ("bad_status", "/gait_status: message 0 is not the controller's status JSON"),
    ],
)
def test_clear_errors_and_nothing_half_written(case, words, footstep_mcap, tmp_path, capsys):
    if case == "missing":
        path = tmp_path / "missing.mcap"
        sb.footstep_bag(path, Q, skip_topics=("/odom",))
    elif case == "wrong_type":
        path = _wrong_type(tmp_path / "wrong.mcap")
    elif case == "truncated":
        path = _truncated(tmp_path / "trunc.mcap", footstep_mcap)
    elif case == "truncated_dir":
        path = _truncated_dir(tmp_path, footstep_mcap)
    elif case in ("absurd_message", "absurd_chunk"):
        path = _patched_length(tmp_path / f"{case}.mcap", footstep_mcap, case.split("_")[1])
    elif case == "killed":
        path = _killed_dir(tmp_path, footstep_mcap)
    elif case == "ros1":
        path = _ros1(tmp_path / "old.bag")
    elif case == "ros1_dir":
        path = tmp_path / "ros1dir"
        path.mkdir()
        _ros1(path / "x.bag")
    elif case == "bad_status":
        path = tmp_path / "bad_status.mcap"
        sb.footstep_bag(path, Q, status_data="not json")
    elif case == "not_a_bag":
        path = tmp_path / "notes.mcap"
        path.write_text("hello\n")
    else:
        path = tmp_path / "empty"
        path.mkdir()
    with pytest.raises(BagError) as err:
        read_bag(path)
    assert str(err.value).startswith(str(path)) and words in str(err.value), str(err.value)
    # The command: exit 2, the same message, and no output file (not even a temporary one);
    # a good bag listed first does not lead to a partial file either.
    out = tmp_path / "out" / "d.npz"
    assert _run_cmd([footstep_mcap, path], out) == 2
    assert words in capsys.readouterr().err
    assert not out.exists() and not any(out.parent.glob("*")) if out.parent.exists() else True
