"""The expert's footholds: on treads, >= 5 cm from every edge, on several worlds of the suites."""

import os

import numpy as np
import pytest

from gail_footstep.expert.planner import ExpertPlanner, nearest_in_intervals, safe_intervals
from gail_footstep.evaluation.metrics import EpisodeMonitor, summarize
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import FlatSpec, StairsSpec, StartPose, WorldSpec, load_suite

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))


def _world(nosing=0.0):
    segs = (FlatSpec(1.5), StairsSpec(steps=3, rise=0.15, tread=0.3, nosing=nosing), FlatSpec(1.2),
            StairsSpec(steps=3, rise=-0.15, tread=0.3, nosing=nosing), FlatSpec(1.5))
    return WorldSpec(name="w", width=1.6, segments=segs, start=StartPose(0.6, 0.0, 0.0))


def test_safe_intervals_hand_computed():
    g = TerrainGeometry.from_spec(_world())
    iv = safe_intervals(g, 0.075)
    # first flat [0, 1.5] -> [0.075, 1.425]; first tread [1.5, 1.8] -> [1.575, 1.725]
    np.testing.assert_allclose(iv[0], [0.075, 1.425])
    np.testing.assert_allclose(iv[1], [1.575, 1.725])
    assert nearest_in_intervals(1.49, iv, 0.0, 3.0) == pytest.approx(1.425)
    assert nearest_in_intervals(1.52, iv, 0.0, 3.0) == pytest.approx(1.575)
    assert nearest_in_intervals(1.52, iv, 0.0, 1.5) == pytest.approx(1.425)


def _walk_kinematically(geometry, n_sets=80):
    """Place the feet exactly where the expert says, set after set; return every foothold."""
    planner = ExpertPlanner(geometry)
    s = geometry.start_pose
    nom = nominal_foot_positions()
    c, sn = np.cos(s.yaw), np.sin(s.yaw)
    feet = np.zeros((4, 3))
    feet[:, :2] = np.array([s.x, s.y]) + nom[:, :2] @ np.array([[c, sn], [-sn, c]])
    feet[:, 2] = geometry.height_at(feet[:, 0], feet[:, 1]) + 0.031
    yaw = s.yaw
    out = []
    for _ in range(n_sets):
        base = np.array([feet[:, 0].mean(), feet[:, 1].mean(), 0.5])
        t = planner.plan(feet, base, yaw)
        if t is None:
            break
        moved = np.linalg.norm(t - feet, axis=1) > 1e-9
        out.extend(t[moved].tolist())
        feet = t
        d = 0.5 * (feet[0] + feet[1]) - 0.5 * (feet[2] + feet[3])
        yaw = float(np.arctan2(d[1], d[0]))
    return np.array(out), feet


@pytest.mark.parametrize("nosing", [0.0, 0.02])
def test_expert_footholds_off_edges_and_reaches_the_end(nosing):
    g = TerrainGeometry.from_spec(_world(nosing))
    holds, feet = _walk_kinematically(g)
    assert len(holds) > 20
    assert np.min(g.edge_distance(holds[:, 0])) >= 0.05
    np.testing.assert_allclose(holds[:, 2], g.height_at(holds[:, 0], holds[:, 1]) + 0.031)
    assert np.all(feet[:, 0] >= g.final_flat.x_start)  # walked onto the final flat


def test_expert_on_suite_worlds_keeps_5cm():
    suite = load_suite(os.path.join(ROOT, "worlds", "test.yaml"))
    for name in list(suite.names)[:4]:
        g = TerrainGeometry.from_spec(suite.world(name))
        holds, _ = _walk_kinematically(g, n_sets=30)
        assert np.min(g.edge_distance(holds[:, 0])) >= 0.05, name


@pytest.mark.parametrize("name", ["down01_r176t339s4", "updown02_r187t286s8"])
def test_expert_walks_down_a_flight_kinematically(name):
    # Both stalled at the top of the descent (front feet at the edge, hind feet far behind: the
    # base could neither reach down nor keep the front shanks off the edge) before the hind pair
    # led when stuck and the base was lowered for reach instead of crouched on descents.
    g = TerrainGeometry.from_spec(load_suite(os.path.join(ROOT, "worlds", "test.yaml")).world(name))
    holds, feet = _walk_kinematically(g, n_sets=70)
    assert np.all(feet[:, 0] >= g.final_flat.x_start)
    assert np.min(g.edge_distance(holds[:, 0])) >= 0.05


def test_expert_steers_back_to_centre():
    # A long first flat before one step: on a flat-only world the whole world is the "final flat"
    # and the expert is done after 0.7 m (that, not slow steering, was the old xfail's cause).
    w = WorldSpec(name="f", width=1.6, segments=(FlatSpec(6.0), StairsSpec(steps=1, rise=0.1, tread=0.3), FlatSpec(1.5)),
                  start=StartPose(0.6, 0.2, 0.2))
    g = TerrainGeometry.from_spec(w)
    _, feet = _walk_kinematically(g, n_sets=25)
    assert abs(feet[:, 1].mean()) < 0.03
    d = 0.5 * (feet[0] + feet[1]) - 0.5 * (feet[2] + feet[3])
    assert abs(np.arctan2(d[1], d[0])) < 0.05


def test_metrics_summary_hand_computed():
    recs = [
        {"traversed": True, "ascended": True, "descended": None, "fell": False, "sim_time_s": 10.0},
        {"traversed": False, "ascended": True, "descended": False, "fell": True, "sim_time_s": 30.0},
    ]
    s = summarize(recs, [0.1, 0.2, 0.05])
    assert s["traversed_rate"] == 0.5 and s["fall_rate"] == 0.5 and s["descended_rate"] == 0.0
    assert s["median_sim_time_s"] == 20.0
    assert s["edge_distance_p01_m"] == pytest.approx(np.percentile([0.1, 0.2, 0.05], 1))


def test_monitor_traversal_and_descent():
    g = TerrainGeometry.from_spec(_world())
    mon = EpisodeMonitor(g)
    ff = g.final_flat
    feet = np.array([[ff.x_start + 0.9, 0.2, 0.031], [ff.x_start + 0.9, -0.2, 0.031],
                     [ff.x_start + 0.1, 0.2, 0.031], [ff.x_start + 0.1, -0.2, 0.031]])
    mon.sample(1.0, np.array([ff.x_start + 0.5, 0.0, 0.45]), np.array([0, 0, 0, 1.0]), feet, np.full(4, 60.0), False)
    r = mon.record(0.1)
    assert r["traversed"] and r["descended"] and not r["fell"]
