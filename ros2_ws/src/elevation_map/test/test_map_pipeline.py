"""Pose buffer and the node's input rules (elevation_map.core.pipeline), without ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import make_T, matrix_to_quat, quat_to_matrix, rot_z

from elevation_map.core import ElevationMap, ElevationMapConfig, MapperNodeConfig, PoseBuffer, PoseLookup, slerp
from elevation_map.core.pipeline import MappingPipeline

Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


def q_yaw(yaw):
    return matrix_to_quat(rot_z(yaw))


def test_slerp_halfway_and_hemisphere():
    q = slerp(q_yaw(0.0), q_yaw(1.0), 0.5)
    np.testing.assert_allclose(quat_to_matrix(q), rot_z(0.5), atol=1e-12)
    q = slerp(q_yaw(0.0), -q_yaw(1.0), 0.25)  # -q is the same rotation: still the short way
    np.testing.assert_allclose(quat_to_matrix(q), rot_z(0.25), atol=1e-12)


def test_pose_buffer_interpolates_and_reports():
    b = PoseBuffer(duration_s=1.0)
    assert b.lookup(0.0)[0] is PoseLookup.EMPTY
    b.add(1.0, [0.0, 0.0, 0.5], q_yaw(0.0))
    b.add(1.1, [0.1, 0.2, 0.5], q_yaw(0.2))
    status, p, q = b.lookup(1.025)
    assert status is PoseLookup.OK
    np.testing.assert_allclose(p, [0.025, 0.05, 0.5])
    np.testing.assert_allclose(quat_to_matrix(q), rot_z(0.05), atol=1e-12)
    assert b.lookup(1.1)[0] is PoseLookup.OK
    assert b.lookup(1.2)[0] is PoseLookup.TOO_NEW
    assert b.lookup(0.99)[0] is PoseLookup.TOO_OLD
    assert not b.add(1.05, [0, 0, 0], Q_ID)  # backwards: refused
    assert not b.add(1.2, [np.nan, 0, 0], Q_ID)
    for k in range(1, 300):  # the window slides
        b.add(1.1 + 0.01 * k, [0, 0, 0], Q_ID)
    assert b.lookup(2.0)[0] is PoseLookup.TOO_OLD and b.lookup(3.5)[0] is PoseLookup.OK
    assert len(b) < 250
    hold = PoseBuffer(1.0, max_hold_s=0.05)
    hold.add(0.0, [1, 2, 3], Q_ID)
    assert hold.lookup(0.04)[0] is PoseLookup.OK and hold.lookup(0.06)[0] is PoseLookup.TOO_NEW


def make_pipeline(**node_kwargs) -> MappingPipeline:
    return MappingPipeline(ElevationMapConfig(), MapperNodeConfig(**node_kwargs), ANYMAL_B.T_base_laser())


ANGLES = np.linspace(-0.5, 0.5, 101)


def flat_ranges(p_base, laser_height_above_ground=None):
    """Exact ranges to the floor z = 0 from the laser of a level base at p_base."""
    T = make_T(np.asarray(p_base, float), np.eye(3)) @ ANYMAL_B.T_base_laser()
    u = np.outer(np.cos(ANGLES), T[:3, 0]) + np.outer(np.sin(ANGLES), T[:3, 1])
    return -T[2, 3] / u[:, 2], T


def test_scan_is_fused_at_the_interpolated_pose():
    pl = make_pipeline()
    pl.add_pose(0.0, [0.0, 0.0, 0.5], Q_ID)
    pl.add_pose(0.1, [0.2, 0.0, 0.5], Q_ID)
    ranges, T = flat_ranges([0.05, 0.0, 0.5])  # the base at t = 0.025
    assert pl.add_scan(0.025, ranges + 0.0, ANGLES, 0.1, 30.0) == []
    ref = ElevationMap()
    ref.move_to(0.05, 0.0)
    ref.fuse_scan(ranges, ANGLES, T, 0.025)
    np.testing.assert_allclose(pl.map.elevation, ref.elevation, atol=1e-12)
    assert pl.counters["scans_fused"] == 1 and np.isfinite(pl.map.elevation).sum() > 20


def test_scan_newer_than_the_poses_waits_for_the_next_pose():
    pl = make_pipeline()
    pl.add_pose(0.0, [0.0, 0.0, 0.5], Q_ID)
    ranges, _ = flat_ranges([0.0, 0.0, 0.5])
    assert pl.add_scan(0.025, ranges, ANGLES, 0.1, 30.0) == []
    assert pl.counters["scans_fused"] == 0
    pl.add_pose(0.03, [0.0, 0.0, 0.5], Q_ID)
    assert pl.counters["scans_fused"] == 1


def test_bad_inputs_are_counted_and_never_raise():
    pl = make_pipeline(max_pose_wait_s=0.1)
    ranges, _ = flat_ranges([0.0, 0.0, 0.5])
    problems = pl.add_scan(0.0, ranges, ANGLES, 0.1, 30.0)
    assert [k for k, _ in problems] == ["scan_before_pose"]
    assert [k for k, _ in pl.add_scan(0.01, ranges, ANGLES[:-1], 0.1, 30.0)] == ["scan_length"]
    assert [k for k, _ in pl.add_scan(math.nan, ranges, ANGLES, 0.1, 30.0)] == ["scan_stamp"]
    assert [k for k, _ in pl.add_pose(0.0, [np.nan, 0, 0], Q_ID)] == ["pose_invalid"]
    for k in range(40):  # poses 1.0 ... 2.95 s
        pl.add_pose(1.0 + 0.05 * k, [0.0, 0.0, 0.5], Q_ID)
    # A (first) scan older than the pose buffer's 0.5 s.
    pl2 = make_pipeline(pose_buffer_s=0.5)
    for k in range(40):
        pl2.add_pose(1.0 + 0.05 * k, [0.0, 0.0, 0.5], Q_ID)
    assert [k for k, _ in pl2.add_scan(1.2, ranges, ANGLES, 0.1, 30.0)] == ["scan_too_old"]
    # NaN and out-of-range ranges are dropped from an otherwise good scan.
    bad = ranges.copy()
    bad[:5] = np.nan
    bad[5:8] = 0.05
    problems = pl.add_scan(2.0, bad, ANGLES, 0.1, 30.0)
    assert sorted(k for k, _ in problems) == ["range_nan", "range_out_of_range"]
    assert (pl.counters["range_nan"], pl.counters["range_out_of_range"], pl.counters["scans_fused"]) == (5, 3, 1)
    # Poses stop: scans wait, then are dropped once the poses lag by more than max_pose_wait_s.
    pl.add_scan(3.0, ranges, ANGLES, 0.1, 30.0)
    assert pl.counters["scan_pose_timeout"] == 0
    problems = pl.add_scan(3.1, ranges, ANGLES, 0.1, 30.0)
    assert pl.counters["scan_pose_timeout"] == 2 and pl.counters["scans_fused"] == 1
    assert all(k == "scan_pose_timeout" for k, _ in problems)


@pytest.mark.parametrize("via", ["pose", "scan"])
def test_time_going_backwards_clears_the_map(via):
    pl = make_pipeline()
    ranges, _ = flat_ranges([0.0, 0.0, 0.5])
    pl.add_pose(5.0, [0.0, 0.0, 0.5], Q_ID)
    pl.add_pose(5.1, [0.0, 0.0, 0.5], Q_ID)
    pl.add_scan(5.05, ranges, ANGLES, 0.1, 30.0)
    assert np.isfinite(pl.map.elevation).any()
    if via == "pose":
        problems = pl.add_pose(0.5, [0.0, 0.0, 0.5], Q_ID)
    else:
        problems = pl.add_scan(0.5, ranges, ANGLES, 0.1, 30.0)
    assert "time_backwards" in [k for k, _ in problems]
    assert pl.counters["time_backwards"] == 1
    assert np.isnan(pl.map.elevation).all()
    # ... and mapping resumes in the new epoch.
    pl.add_pose(0.6, [0.0, 0.0, 0.5], Q_ID)
    pl.add_pose(0.7, [0.0, 0.0, 0.5], Q_ID)
    pl.add_scan(0.65, ranges, ANGLES, 0.1, 30.0)
    assert np.isfinite(pl.map.elevation).any()


def test_publish_rate_in_scan_time():
    ranges, _ = flat_ranges([0.0, 0.0, 0.5])
    for rate, expected in [(5.0, [0.0, 0.2, 0.4]), (0.0, [0.025 * k for k in range(21)])]:
        pl = make_pipeline(publish_rate_hz=rate)
        pl.add_pose(0.0, [0.0, 0.0, 0.5], Q_ID)
        pl.add_pose(1.0, [0.0, 0.0, 0.5], Q_ID)
        published = []
        for k in range(21):
            pl.add_scan(0.025 * k, ranges, ANGLES, 0.1, 30.0)
            if pl.publish_due():
                published.append(pl.last_fused_s)
            assert not pl.publish_due()  # once per fused scan at most
        assert published == pytest.approx(expected)


def test_node_config_validation():
    for kwargs, name in [
        ({"publish_rate_hz": -1.0}, "publish_rate_hz"),
        ({"pose_buffer_s": 0.0}, "pose_buffer_s"),
        ({"map_frame": ""}, "map_frame"),
    ]:
        with pytest.raises(ValueError, match=name):
            MapperNodeConfig(**kwargs)
