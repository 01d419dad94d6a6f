"""The expert's footholds: on treads, >= 5 cm from every edge, on several worlds of the suites."""

import os

import numpy as np
import pytest

from gail_footstep.expert.planner import ExpertConfig, ExpertPlanner, StuckRelaxation, nearest_in_intervals
from gail_footstep.feasibility import FeasibilityConfig, safe_intervals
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
    w = WorldSpec(
        name="f",
        width=1.6,
        segments=(FlatSpec(6.0), StairsSpec(steps=1, rise=0.1, tread=0.3), FlatSpec(1.5)),
        start=StartPose(0.6, 0.2, 0.2),
    )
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


def test_set_search_avoids_a_first_step_that_blocks_the_rest():
    """Stubbed per-leg options (costs in m): LH may go to A (+0.10 m, cost 0) or B (+0.05 m,
    cost 0.05); with LH at A no other leg has a passing foothold (each keeps, cost 0.3), with LH
    at B each moves 0.1 m at cost 0. Greedy (set_branching=1) sum: 0 + 3 x 0.3 = 0.9 -> A; the
    search with 2 options: 0.05 + 0 + 0 + 0 = 0.05 -> B and every leg moves."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.0, 0.25, 0.031], [1.0, -0.25, 0.031], [0.1, 0.25, 0.031], [0.1, -0.25, 0.031]])
    A, B = feet[2] + [0.10, 0.0, 0.0], feet[2] + [0.05, 0.0, 0.0]

    def fake_options(stance, leg, desired, half_x, half_w):  # the first set_branching passing
        if leg == 2:
            return [(A.copy(), 0.0), (B.copy(), 0.05)][: planner.config.set_branching], 0.3
        if np.allclose(stance[2], B):
            return [(feet[leg] + [0.1, 0.0, 0.0], 0.0)], 0.3
        return [], 0.3

    for branching, want_lh, moved in ((1, A, [2]), (2, B, [0, 1, 2, 3])):
        planner = ExpertPlanner(g, ExpertConfig(set_branching=branching))
        planner._leg_options = fake_options
        out = planner._choose(feet, np.zeros((4, 2)), 0.3, 0.6)
        np.testing.assert_allclose(out[2], want_lh)
        assert [i for i in range(4) if not np.allclose(out[i], feet[i])] == moved


def test_pair_split_cost_hand_computed():
    """_splits: max(|z_LF - z_RF| - 0.05, 0) / 0.1. Fronts 0.2 m apart -> 1.5; 0.15 m -> 1.0; 3 cm
    -> 0; the hind feet, a tread apart, do not count."""
    feet = np.array([[2.0, 0.25, 0.231], [2.0, -0.25, 0.031], [1.4, 0.25, 0.181], [1.4, -0.25, 0.031]])
    assert ExpertPlanner._splits(feet) == pytest.approx(1.5)
    feet[0, 2] = 0.181
    assert ExpertPlanner._splits(feet) == pytest.approx(1.0)
    feet[0, 2] = 0.061
    assert ExpertPlanner._splits(feet) == 0.0


def test_set_search_keeps_a_pair_on_one_tread():
    """Stubbed options: only RF (the last leg) can step, onto the next tread 0.2 m lower, at cost
    0; keeping it costs 4.0 (its desired x is past an edge). Without the split cost the set moves
    RF alone (0 + 3 keeps of 0 < 4.0) and leaves LF a tread behind; with pair_split_cost_m = 10
    that set costs 10 x 1.5 = 15 > 4.0, and the search keeps RF with its partner."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.9, 0.25, 0.031], [1.9, -0.25, 0.031], [1.4, 0.25, 0.031], [1.4, -0.25, 0.031]])
    down = feet[1] + [0.3, 0.0, -0.2]

    def fake_options(stance, leg, desired, half_x, half_w):
        return ([(down.copy(), 0.0)], 4.0) if leg == 1 else ([], 0.0)

    for cost, rf in ((0.0, down), (10.0, feet[1])):
        planner = ExpertPlanner(g, ExpertConfig(pair_split_cost_m=cost))
        planner._leg_options = fake_options
        planner._fallback = lambda f, *a: f.copy()  # an all-keep answer stays all-keep here
        np.testing.assert_allclose(planner._choose(feet, np.zeros((4, 2)), 0.3, 0.6)[1], rf)


def test_set_search_without_its_fallback_keeps_every_foot():
    """Stubbed options: no leg has a passing candidate, so the search's best set keeps every foot.
    By default the fallback answers (here a stub that moves LH 0.1 m); with fallback=False the kept
    stance comes back."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.9, 0.25, 0.031], [1.9, -0.25, 0.031], [1.4, 0.25, 0.031], [1.4, -0.25, 0.031]])
    planner = ExpertPlanner(g)
    planner._leg_options = lambda stance, leg, desired, half_x, half_w: ([], 1.0)
    moved = feet.copy()
    moved[2, 0] += 0.1
    planner._fallback = lambda f, *a: moved.copy()
    np.testing.assert_allclose(planner._choose(feet, np.zeros((4, 2)), 0.3, 0.6), moved)
    np.testing.assert_allclose(planner._choose(feet, np.zeros((4, 2)), 0.3, 0.6, fallback=False), feet)
    np.testing.assert_allclose(planner.footholds_near(feet, feet[:, :2], fallback=False), feet)


def test_pair_split_cost_on_the_descent_that_stalled():
    """train.yaml down07_r188t316s8, the feet measured in physics before the set that began its
    dead end (fronts on the first tread down, hinds on the landing): without the split cost the
    planner sends RF one tread lower alone (LF stayed a tread behind and never followed: the
    robot stalled); with the default it moves neither front foot this set."""
    g = TerrainGeometry.from_spec(load_suite(os.path.join(ROOT, "worlds", "train.yaml")).world("down07_r188t316s8"))
    feet = np.array([[1.982, 0.25, -0.157], [1.978, -0.242, -0.157], [1.554, 0.25, 0.031], [1.548, -0.242, 0.031]])
    base = np.array([1.77, 0.0, 0.34])
    split = ExpertPlanner(g, ExpertConfig(pair_split_cost_m=0.0)).plan(feet, base, 0.0)
    assert split[1, 2] < split[0, 2] - 0.15  # RF a tread below LF
    paired = ExpertPlanner(g).plan(feet, base, 0.0)
    assert abs(paired[0, 2] - paired[1, 2]) < 0.05


def test_shorter_step_lets_both_hind_feet_climb_on_the_world_that_stalled():
    """test.yaml up03_r200t304s7, the feet measured in physics before the set that began its dead
    end (fronts two treads up, hinds on the floor 0.38 m before the first riser at 1.744 m). Each
    hind foot passes the replay at 1.52 m alone, but after LH at 1.52 the base shift for RH's swing
    puts LH's shank 3.4 cm into the riser, and the two cheapest options per leg are 1 cm apart.
    Without the shorter option (shorter_step_m = 0) the set moves RH alone and keeps LH; with the
    default (0.06 m) LH takes a step at least 6 cm shorter and both hind feet move."""
    g = TerrainGeometry.from_spec(load_suite(os.path.join(ROOT, "worlds", "test.yaml")).world("up03_r200t304s7"))
    feet = np.array([[2.134, 0.258, 0.427], [2.126, -0.241, 0.43], [1.362, 0.25, 0.028], [1.351, -0.232, 0.027]])
    alone = ExpertPlanner(g, ExpertConfig(shorter_step_m=0.0)).next_set(feet, 0.0)
    assert np.allclose(alone[2], feet[2]) and alone[3, 0] > feet[3, 0] + 0.1
    both = ExpertPlanner(g).next_set(feet, 0.0)
    assert both[2, 0] > feet[2, 0] + 0.05 and both[3, 0] > feet[3, 0] + 0.1
    assert both[2, 0] <= 1.522 - 0.06 + 1e-9  # LH's shorter option (its cheapest: 1.522, on its 1 cm grid)
    assert both[:, 2] == pytest.approx([0.431, 0.431, 0.031, 0.031], abs=0.002)  # no foot changed tread


def test_leg_options_add_a_step_shorter_by_shorter_step_m():
    """Flat ground, nothing in the way: the two cheapest passing options are the desired x and 1 cm
    ahead (cost 0 and 0.01), the third the first one at least 0.06 m behind the desired x
    (behind costs 2x: 0.12); with shorter_step_m = 0 only the two."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.0, 0.25, 0.031], [1.0, -0.25, 0.031], [0.2, 0.25, 0.031], [0.2, -0.25, 0.031]])
    desired = feet[:, :2].copy()
    desired[2, 0] = 0.35
    for shorter, xs in ((0.06, [0.35, 0.36, 0.29]), (0.0, [0.35, 0.36])):
        planner = ExpertPlanner(g, ExpertConfig(shorter_step_m=shorter))
        options, keep = planner._leg_options(feet, 2, desired, 0.35, 0.6)
        assert [round(float(c[0]), 3) for c, _ in options] == xs
        assert [c for _, c in options] == pytest.approx([0.0, 0.01, 0.12][: len(xs)])
        assert keep == pytest.approx(2.0 * 0.15)


def test_a_front_foot_stays_the_same_side_gap_ahead_of_its_hind_foot():
    """Flat ground, LF at 1.25 m with LH at 1.05 m (0.20 m behind, min_same_side_gap_m) and LF's
    desired x 1.15 m: LF may step back by back_step_m (0.04 m, to 1.21 m) but not closer than
    0.20 m to LH, so its cheapest option is 1.25 m (0.10 m ahead of the desired x: cost 0.10) and
    none is behind it; with the gap at 0.15 m the cheapest is 1.21 m (cost 0.06). On train.yaml
    updown17_r179t314s5 e1 LH stepped up to 0.204 m behind LF, LF then stepped back 4 cm and the
    next sets shrank the stance to 0.16 m at the top of the descent: a fall."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.25, 0.25, 0.031], [1.25, -0.25, 0.031], [1.05, 0.25, 0.031], [1.05, -0.25, 0.031]])
    desired = feet[:, :2].copy()
    desired[0, 0] = 1.15
    for gap, first, cost in ((0.20, 1.25, 0.10), (0.15, 1.21, 0.06)):
        planner = ExpertPlanner(g, ExpertConfig(shorter_step_m=0.0), rules=FeasibilityConfig(min_same_side_gap_m=gap))
        options, _ = planner._leg_options(feet, 0, desired, 0.35, 0.6)
        xs = [float(c[0]) for c, _ in options]
        assert xs[0] == pytest.approx(first) and min(xs) >= first - 1e-9
        assert options[0][1] == pytest.approx(cost)


def test_fallback_takes_a_failing_foothold_only_above_the_clearance_floor():
    """No set passes: per leg the best-scoring failing candidate if its score (smallest shank
    clearance at the pre-swing pose) >= fallback_min_clearance_m = -0.03 m, else the foot stays.
    LH: scores -0.05 and -0.02 -> the -0.02 one; every other leg: only -0.05 -> stays."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[1.0, 0.25, 0.031], [1.0, -0.25, 0.031], [0.1, 0.25, 0.031], [0.1, -0.25, 0.031]])
    planner = ExpertPlanner(g)

    def fake_options(stance, leg, desired, half_x, half_w, scored=False):
        assert scored
        a, b = stance[leg] + [0.1, 0.0, 0.0], stance[leg] + [0.2, 0.0, 0.0]
        return ([(a, 0.0, -0.05), (b, 0.1, -0.02)] if leg == 2 else [(a, 0.0, -0.05)]), 0.3

    planner._leg_options = fake_options
    out = planner._fallback(feet, np.zeros((4, 2)), 0.3, 0.6)
    np.testing.assert_allclose(out[2], feet[2] + [0.2, 0.0, 0.0])
    np.testing.assert_allclose(np.delete(out, 2, axis=0), np.delete(feet, 2, axis=0))


def test_plan_reuses_an_all_keep_answer_for_the_same_feet():
    """After a plan that kept every foot, feet within 5 mm get that answer without a new search;
    feet 1 cm away are planned again. Each all-keep answer is a stuck plan: the fourth in a row
    (stuck.escalate_calls = 3) is searched again, with the relaxed rules."""
    g = TerrainGeometry.from_spec(_world())
    planner = ExpertPlanner(g)
    calls = []

    def fake_plan(feet, yaw, relaxed=False):
        calls.append(relaxed)
        return feet.copy()

    planner._plan = fake_plan
    feet = np.array([[1.0, 0.25, 0.031], [1.0, -0.25, 0.031], [0.1, 0.25, 0.031], [0.1, -0.25, 0.031]])
    base = np.array([0.55, 0.0, 0.5])
    planner.plan(feet, base, 0.0)
    out = planner.plan(feet + 0.003, base, 0.0)
    assert len(calls) == 1
    np.testing.assert_allclose(out, feet)
    planner.plan(feet + 0.01, base, 0.0)
    assert calls == [False, False] and planner.stuck_calls == 3
    planner.plan(feet + 0.01, base, 0.0)
    assert calls == [False, False, True] and planner.relaxed_plans == 1


def test_stuck_escalation_breaks_the_descent_dead_end():
    """train.yaml down07_r188t316s8 episode 2, the feet measured in physics 110 s in (front pair on
    a tread, hind pair one tread up and min_same_side_gap_m behind them; every plan moved a foot
    by 1-3 cm and the robot stalled): the default rules give the same stuck plan (the feet's
    centroid moves < min_progress_m) call after call. After stuck.escalate_calls = 3 such calls
    the relaxed rules (no pair split cost, ...) send RF one tread (0.188 m) down and the stuck
    count restarts; with stuck.escalate_calls = 0 the fifth call is still the stuck plan. The state
    was measured before shorter_step_m, which finds a set here that moves the centroid 3.7 cm on
    the same treads, so the test switches it off to keep the dead end."""
    g = TerrainGeometry.from_spec(load_suite(os.path.join(ROOT, "worlds", "train.yaml")).world("down07_r188t316s8"))
    feet = np.array([[2.903, 0.27, -0.721], [2.818, -0.225, -0.72], [2.644, 0.253, -0.524], [2.598, -0.232, -0.533]])
    base = np.array([2.714, 0.057, -0.237])
    planner = ExpertPlanner(g, ExpertConfig(shorter_step_m=0.0))
    assert planner.config.stuck.escalate_calls == 3
    for k in range(3):
        t = planner.plan(feet, base, 0.042)
        assert np.mean(t[:, 0] - feet[:, 0]) < planner.config.min_progress_m
        assert planner.stuck_calls == k + 1 and planner.relaxed_plans == 0
    t = planner.plan(feet, base, 0.042)
    assert planner.relaxed_plans == 1 and planner.stuck_calls == 0
    assert t[1, 2] == pytest.approx(feet[1, 2] - 0.188, abs=0.01)  # RF one tread down
    assert t[1, 0] - feet[1, 0] > 0.3
    never = ExpertPlanner(g, ExpertConfig(stuck=StuckRelaxation(escalate_calls=0), shorter_step_m=0.0))
    for _ in range(5):
        t = never.plan(feet, base, 0.042)
    assert never.relaxed_plans == 0 and np.all(np.abs(t[:, 2] - feet[:, 2]) < 0.02)
    planner.reset()
    assert planner.stuck_calls == 0


def test_stuck_config_is_the_config_with_the_stuck_values():
    cfg = ExpertConfig(stuck=StuckRelaxation(max_span_slack_m=0.09))
    r, rules = cfg.relaxed(), cfg.relaxed_rules(FeasibilityConfig())
    assert r.pair_split_cost_m == 0.0 and r.stride_m == cfg.stride_m
    assert (
        rules.reach_margin_down_m,
        rules.reach_margin_out_m,
        rules.min_shank_clearance_m,
        rules.max_span_slack_m,
    ) == (0.005, 0.0, 0.015, 0.09)
    assert FeasibilityConfig().max_span_slack_m == 0.03 and rules.max_pair_rise_m == FeasibilityConfig().max_pair_rise_m
    with pytest.raises(ValueError, match="stuck.escalate_calls"):
        StuckRelaxation(escalate_calls=-1)
    with pytest.raises(ValueError, match="stuck.reach_margin_down_m"):
        StuckRelaxation(reach_margin_down_m=-0.01)


@pytest.mark.parametrize("gap, allowed_max_x", [(0.35, 2.0 - 0.35), (0.30, 2.0 - 0.30), (0.20, 2.0 - 0.20)])
def test_climb_gap_keeps_a_lower_hind_foot_farther_behind_its_front_foot(gap, allowed_max_x):
    """_world(): treads [1.5, 1.8] at z 0.15 and [1.8, 2.1] at 0.30. LF stands at x 2.0 on the
    0.30 tread; LH (on the flat, x 1.45) is desired at 1.75. Hind candidates on the 0.15 tread
    are > 5 cm below LF, so they must be min_same_side_gap_climb_m behind it: at 0.35 none past
    x 1.65 (the tread's safe part is [1.575, 1.725]), at 0.20 the usual gap allows up to 1.725."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[2.0, 0.25, 0.331], [2.0, -0.25, 0.331], [1.45, 0.25, 0.031], [1.45, -0.25, 0.031]])
    planner = ExpertPlanner(g, rules=FeasibilityConfig(min_same_side_gap_climb_m=gap))
    desired = np.array([[2.2, 0.25], [2.2, -0.25], [1.75, 0.25], [1.75, -0.25]])
    options, _ = planner._leg_options(feet, 2, desired, 0.3, 0.6, scored=True)
    xs = np.array([c[0] for c, _, _ in options])
    on_tread = xs[xs > 1.5]
    assert on_tread.size > 0 and np.all(on_tread <= allowed_max_x + 1e-9)
    assert np.max(on_tread) > min(allowed_max_x, 1.725) - 0.015  # the bound is reached, not below it


@pytest.mark.parametrize("limit, lh, upper_tread", [
    (0.40, (1.45, 0.031), False),  # 0.481 - 0.031 = 0.45 > 0.40
    (0.50, (1.45, 0.031), True),  # 0.45 <= 0.50
    (0.40, (1.65, 0.181), True),  # both hind feet on the 0.15 tread: 0.481 - 0.181 = 0.30 <= 0.40
    (float("inf"), (1.45, 0.031), True),  # off
])
def test_a_front_foot_climbs_at_most_max_front_over_hind_above_the_lower_hind_foot(limit, lh, upper_tread):
    """_world(): treads [1.5, 1.8] at z 0.15, [1.8, 2.1] at 0.30, [2.1, 2.4] at 0.45. LF stands at
    x 2.0 on the 0.30 tread (centre z 0.331), RH on the 0.15 tread (0.181), LH at `lh`. LF is
    desired at 2.25, on the 0.45 tread's safe part [2.175, 2.325] (centre z 0.481). Candidates
    there climb (> 5 cm above LF), so they need 0.481 - min(z_LH, z_RH) <= max_front_over_hind_m;
    the 0.30 tread's candidates (no climb) stay either way. Half span 0.45 puts the span bound
    (LH + 0.9 + 0.03) past the upper tread."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[2.0, 0.25, 0.331], [2.0, -0.25, 0.331], [lh[0], 0.25, lh[1]], [1.65, -0.25, 0.181]])
    # The tread-count rule (max_front_treads_over_hind) is off here: this test is the height rule's.
    planner = ExpertPlanner(g, rules=FeasibilityConfig(max_front_over_hind_m=limit, max_front_treads_over_hind=0))
    desired = np.array([[2.25, 0.25], [2.25, -0.25], [1.7, 0.25], [1.7, -0.25]])
    options, _ = planner._leg_options(feet, 0, desired, 0.45, 0.6, scored=True)
    xs = np.array([c[0] for c, _, _ in options])
    assert np.any((xs >= 1.875 - 1e-9) & (xs <= 2.025 + 1e-9))  # the 0.30 tread: never masked
    assert bool(np.any(xs > 2.1)) == upper_tread
    if upper_tread:
        assert np.all((xs[xs > 2.1] >= 2.175 - 1e-9) & (xs[xs > 2.1] <= 2.325 + 1e-9))
    with pytest.raises(ValueError, match="max_front_over_hind_m"):
        FeasibilityConfig(max_front_over_hind_m=0.0)


@pytest.mark.parametrize("treads, lh, upper_tread", [
    (2, (1.45, 0.031), False),  # LH on the floor (tread 0): the 0.45 tread is tread 3, 3 - 0 > 2
    (3, (1.45, 0.031), True),  # 3 - 0 <= 3
    (2, (1.65, 0.181), True),  # both hind feet on tread 1: 3 - 1 <= 2
    (0, (1.45, 0.031), True),  # off
])
def test_a_front_foot_climbs_at_most_max_front_treads_over_hind_above_the_lower_hind_tread(treads, lh, upper_tread):
    """The stance of the test above, the height rule off (inf): the tread-count rule alone decides
    whether LF may go to the 0.45 tread (tread 3 of _world(), the floor is tread 0)."""
    g = TerrainGeometry.from_spec(_world())
    feet = np.array([[2.0, 0.25, 0.331], [2.0, -0.25, 0.331], [lh[0], 0.25, lh[1]], [1.65, -0.25, 0.181]])
    planner = ExpertPlanner(g, rules=FeasibilityConfig(max_front_over_hind_m=float("inf"),
                                                       max_front_treads_over_hind=treads))
    desired = np.array([[2.25, 0.25], [2.25, -0.25], [1.7, 0.25], [1.7, -0.25]])
    options, _ = planner._leg_options(feet, 0, desired, 0.45, 0.6, scored=True)
    xs = np.array([c[0] for c, _, _ in options])
    assert np.any((xs >= 1.875 - 1e-9) & (xs <= 2.025 + 1e-9))  # the 0.30 tread: never masked
    assert bool(np.any(xs > 2.1)) == upper_tread
    with pytest.raises(ValueError, match="max_front_treads_over_hind"):
        FeasibilityConfig(max_front_treads_over_hind=-1)
