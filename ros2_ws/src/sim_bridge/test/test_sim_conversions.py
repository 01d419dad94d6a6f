"""sim_node's message conversions: joint commands by name, stamps, odometry twist frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge import conversions as cv
from sim_bridge.robot.model import JOINT_NAMES

HELD = np.arange(12, dtype=float)


def test_a_subset_of_joints_updates_only_those():
    q, problem = cv.merge_joint_command(["RH_KFE", "LF_HAA"], [-1.0, 0.5], HELD)
    assert problem == ""
    expected = HELD.copy()
    expected[11], expected[0] = -1.0, 0.5
    assert np.array_equal(q, expected)
    assert np.array_equal(HELD, np.arange(12.0))  # the held targets are not modified


@pytest.mark.parametrize(
    "names, positions, word",
    [
        (["LF_HAA", "XX_HAA"], [0.0, 0.0], "unknown"),
        (["LF_HAA", "LF_HFE"], [0.0], "names but"),
        (["LF_HAA"], [math.nan], "non-finite"),
        (["LF_HAA"], [-math.inf], "non-finite"),
        (["LF_HAA", "LF_HAA"], [0.0, 1.0], "repeated"),
        ([], [], "no joint names"),
    ],
)
def test_bad_commands_are_dropped_with_a_reason(names, positions, word):
    q, problem = cv.merge_joint_command(names, positions, HELD)
    assert q is None and word in problem


def test_all_joints_in_any_order():
    names = list(reversed(JOINT_NAMES))
    q, _ = cv.merge_joint_command(names, list(range(12)), HELD)
    assert np.array_equal(q, np.arange(12.0)[::-1])


def test_stamp():
    t = cv.stamp(12.25)
    assert (t.sec, t.nanosec) == (12, 250_000_000)
    assert cv.stamp(0.9999999999).nanosec <= 999_999_999


def test_odometry_twist_is_in_the_base_frame():
    yaw = math.pi / 2  # base x points along world y
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    q = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
    msg = cv.fill_odometry(cv.odometry_msg(), cv.stamp(1.0), [1.0, 2.0, 0.5], q,
                           np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.3]), R)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    assert (lin.x, lin.y, lin.z) == pytest.approx((1.0, 0.0, 0.0))  # moving along world y = base x
    assert ang.z == pytest.approx(0.3)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base")
    assert msg.pose.pose.position.y == 2.0


def test_laser_scan_ranges_round_trip():
    from sim_bridge.sensors.laser import LaserConfig

    msg = cv.laser_scan_msg(LaserConfig(), 40.0)
    r = np.linspace(0.1, 30.0, 1081).astype(np.float32)
    r[5] = np.inf
    cv.fill_laser_scan(msg, cv.stamp(0.5), r)
    assert np.array_equal(np.asarray(msg.ranges, dtype=np.float32), r)
    assert msg.scan_time == pytest.approx(0.025)
    assert msg.header.frame_id == "laser"


def test_the_packed_tf_bytes_are_the_filled_message():
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from tf2_msgs.msg import TFMessage

    from sim_bridge.robot.model import ANYMAL_B

    q0 = ANYMAL_B.nominal_joint_positions()
    packer = cv.TfStatePacker(q0)
    rng = np.random.default_rng(3)
    for t_s in (0.0, 12.345, 4000.5):  # the template's numbers are all replaced, every time
        q = q0 + rng.normal(0.0, 0.3, 12)
        p = rng.normal(0.0, 2.0, 3)
        quat = rng.normal(0.0, 1.0, 4)
        quat /= np.linalg.norm(quat)
        t = cv.stamp(t_s)
        raw = packer.pack(t, p, quat, q)
        expected = cv.fill_tf_state(cv.tf_state_msg(q0), t, p, quat, q)
        assert deserialize_message(raw, TFMessage) == expected
        decoded = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, "tf2_msgs/msg/TFMessage")  # independent
        assert [ts.child_frame_id for ts in decoded.transforms] == [ts.child_frame_id for ts in expected.transforms]
        assert decoded.transforms[0].transform.translation.x == p[0]
        assert decoded.transforms[5].header.stamp.nanosec == t.nanosec
