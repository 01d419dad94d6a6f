"""The closed loop's adapters without spinning: plan/status conversions, input sync, plan trigger,
and swing_controller_node's callbacks (malformed plans refused, commands keep flowing)."""

import json
import math
import os

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gail_footstep import conversions as cv
from gail_footstep.closed_loop import InputSync, PlanTrigger, feet_in_odom
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES, LEG_NAMES

TARGETS = np.array([[1.0, 0.25, 0.03], [1.0, -0.25, 0.03], [0.1, 0.25, 0.03], [0.1, -0.25, 0.03]])


def test_plan_round_trip_in_leg_order():
    msg = cv.plan_msg(TARGETS, 12.345)
    assert msg.header.frame_id == "odom" and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_000_000)
    assert [p.orientation.w for p in msg.poses] == [1.0] * 4
    p, problem = cv.plan_to_array(msg)
    assert problem == "" and p.shape == (4, 3)
    np.testing.assert_array_equal(p, TARGETS)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda m: m.poses.pop(), "poses has 3 entries, expected 4 (LF RF LH RH)"),
        (lambda m: m.poses.append(m.poses[0]), "poses has 5 entries, expected 4 (LF RF LH RH)"),
        (lambda m: setattr(m.poses[2].position, "y", math.nan), "poses[2].position.y (LH) is nan"),
        (lambda m: setattr(m.poses[1].position, "z", math.inf), "poses[1].position.z (RF) is inf"),
        (lambda m: setattr(m.header, "frame_id", "map"), "header.frame_id is 'map', expected 'odom'"),
        (lambda m: setattr(m.header, "frame_id", ""), "header.frame_id is '', expected 'odom'"),
    ],
)
def test_malformed_plans_are_refused_naming_the_field(mutate, expected):
    msg = cv.plan_msg(TARGETS, 1.0)
    mutate(msg)
    p, problem = cv.plan_to_array(msg)
    assert p is None and problem == expected


def test_gait_status_json_has_the_documented_keys():
    status = {"phase": "swing", "swing_leg": "RH", "set": 3, "busy": True, "completed_sets": 3,
              "last_completed_set": 2, "touchdowns": 13}
    events = [{"event": "touchdown", "leg": "LH", "t": 4.5, "p_world_foot": [1.0, 0.2, float("nan")]},
              {"event": "set_complete", "set": 2, "t": 4.6}]
    msg = cv.gait_status_msg(status, 4.61, True, events, plans_refused=1)
    body = json.loads(msg.data)  # strict JSON: the NaN became null
    assert body == {"t": 4.61, "ready": True, "phase": "swing", "swing_leg": "RH", "set_index": 3, "busy": True,
                    "set_complete": True, "completed_sets": 3, "last_completed_set": 2, "touchdowns": 13,
                    "plans_refused": 1,
                    "events": [{"event": "touchdown", "leg": "LH", "t": 4.5, "p_world_foot": [1.0, 0.2, None]},
                               {"event": "set_complete", "set": 2, "t": 4.6}]}
    parsed, problem = cv.parse_gait_status(msg)
    assert problem == "" and parsed == body
    assert cv.parse_gait_status(String(data="set 2"))[0] is None
    assert "lacks keys" in cv.parse_gait_status(String(data='{"t": 1}'))[1]


def test_joint_positions_reorders_by_name_and_refuses_partial_states():
    names = list(reversed(JOINT_NAMES))
    q, problem = cv.joint_positions(JointState(name=names, position=[float(i) for i in range(12)]))
    assert problem == ""
    np.testing.assert_array_equal(q, np.arange(12.0)[::-1])  # JOINT_NAMES[k] got 11 - k
    q, problem = cv.joint_positions(JointState(name=names[:11], position=[0.0] * 11))
    assert q is None and problem == "name has 11 entries, expected 12"


def test_feet_in_odom_rotates_and_translates():
    # Base at (1, 2, 0.5) yawed +90 deg: a foot at base (0.4, 0.2, -0.5) is at odom (1-0.2, 2+0.4, 0).
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    p = feet_in_odom([1.0, 2.0, 0.5], R, np.array([[0.4, 0.2, -0.5]] * 4))
    np.testing.assert_allclose(p, [[0.8, 2.4, 0.0]] * 4)


def _feed(sync, stamp_ns, keys=("joints", 0, 1, 2, 3, "odom")):
    return [sync.update(k, stamp_ns) for k in keys]


def test_input_sync_ticks_once_per_complete_stamp():
    sync = InputSync(0.01, 0.03)
    assert _feed(sync, 10_000_000) == [None] * 5 + [10_000_000]  # due when the last (odom) arrives
    assert _feed(sync, 20_000_000) == [None] * 5 + [20_000_000]
    assert sync.update("odom", 20_000_000) is None  # a repeat does not tick twice
    # /odom of 30 ms and 40 ms lost: tick on the joints once they are 30 ms past the last tick.
    assert _feed(sync, 30_000_000, ("joints", 0, 1, 2, 3)) == [None] * 5
    assert _feed(sync, 40_000_000, ("joints", 0, 1, 2, 3)) == [None] * 5
    assert sync.update("joints", 50_000_000) == 50_000_000 and sync.skewed_ticks == 1


def test_input_sync_respects_the_control_period():
    sync = InputSync(0.02, 0.05)
    ticks = [t for k in range(1, 9) for t in _feed(sync, k * 10_000_000) if t is not None]
    assert ticks == [10_000_000, 30_000_000, 50_000_000, 70_000_000]


def test_plan_trigger_first_plan_then_one_per_completed_set_and_retry():
    trig = PlanTrigger(retry_s=2.0)
    st = lambda t, busy, done, ready=True: {"t": t, "ready": ready, "busy": busy, "completed_sets": done}  # noqa: E731
    assert not trig.due(st(0.0, False, 0, ready=False))
    assert trig.due(st(0.1, False, 0))
    trig.mark_sent(st(0.1, False, 0))
    assert not trig.due(st(0.2, False, 0))  # a status from before the plan arrived
    assert not trig.due(st(1.0, True, 0))
    assert trig.due(st(6.0, False, 1))  # set complete
    trig.mark_sent(st(6.0, False, 1))
    assert not trig.due(st(7.9, False, 1))
    assert trig.due(st(8.1, False, 1))  # still idle 2 s later: the plan was lost or refused
    trig.done = True
    assert not trig.due(st(20.0, False, 5))



def test_plan_trigger_ignores_statuses_received_before_the_publish():
    """A slow plan (act() took 3 s of sim): the idle statuses queued meanwhile must not trigger a
    retry (the controller would refuse the duplicate: "set N still running"); the retry counts
    from the first status received after the publish."""
    trig = PlanTrigger(retry_s=2.0)
    st = lambda t, busy, done: {"t": t, "ready": True, "busy": busy, "completed_sets": done}  # noqa: E731
    ns = 1_000_000_000
    assert trig.due(st(10.0, False, 3), received_ns=100 * ns)
    trig.mark_sent(st(10.0, False, 3), sent_ns=103 * ns)  # published 3 s (wall) later
    assert trig.t_sent is None
    for k, t in enumerate((11.0, 12.5, 13.0)):  # queued during the computation: t - 10 >= 2 s, idle
        assert not trig.due(st(t, False, 3), received_ns=int((100.5 + k) * ns))
    assert trig.stale_statuses == 3
    assert not trig.due(st(13.1, False, 3), received_ns=103 * ns + 1)  # sent before the plan arrived
    assert trig.t_sent == 13.1
    assert not trig.due(st(13.2, True, 3), received_ns=104 * ns)  # the set runs
    assert trig.due(st(18.0, False, 4), received_ns=109 * ns)  # and completes
    trig.mark_sent(st(18.0, False, 4), sent_ns=109 * ns + 5)
    assert not trig.due(st(18.1, False, 4), received_ns=109 * ns + 9)  # first after the publish
    assert not trig.due(st(20.0, False, 4), received_ns=111 * ns)
    assert trig.due(st(20.2, False, 4), received_ns=111 * ns + 2)  # 2.1 s idle: lost or refused
    assert trig.stale_statuses == 3


# ---------------------------------------------------------------------- the node's callbacks
@pytest.fixture
def controller_node(request):
    survey_pitch = getattr(request, "param", 0.0)
    from gail_footstep.nodes.swing_controller_node import SwingControllerNode

    # Without the start-up survey (tested on its own below), which holds off the first plan.
    rclpy.init(args=["--ros-args", "-p", f"survey_pitch_rad:={survey_pitch}"])
    node = SwingControllerNode()
    sent = {"cmd": [], "status": []}
    node.pub_cmd.publish = sent["cmd"].append
    node.pub_status.publish = lambda m: sent["status"].append(json.loads(m.data))
    yield node, sent
    node.destroy_node()
    rclpy.try_shutdown()


def _state(node, t_s, q, p_base):
    stamp = cv.stamp(t_s)
    node._on_joints(JointState(header=_hdr(stamp), name=list(JOINT_NAMES), position=[float(v) for v in q]))
    for i, leg in enumerate(LEG_NAMES):
        w = WrenchStamped(header=_hdr(stamp, f"{leg}_FOOT"))
        w.wrench.force.z = 100.0
        node._on_contact(i, w)
    odom = Odometry(header=_hdr(stamp))
    odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z = map(float, p_base)
    odom.pose.pose.orientation.w = 1.0
    node._on_odom(odom)


@pytest.mark.parametrize("controller_node", [0.25], indirect=True)
def test_node_surveys_first_and_refuses_plans_until_it_ends(controller_node):
    """The default start-up survey (0.25 rad over 3 s): /gait_status says phase "survey", busy, and
    a plan in that time is refused with the reason; the phase is idle again after 3 s."""
    node, sent = controller_node
    q0 = ANYMAL_B.nominal_joint_positions()
    p_base = np.array([1.0, 0.0, 0.5])
    _state(node, 0.01, q0, p_base)
    first = sent["status"][-1]
    assert (first["phase"], first["busy"]) == ("survey", True)
    assert [e["event"] for e in first["events"]] == ["survey"]
    node._on_plan(cv.plan_msg(feet_in_odom(p_base, np.eye(3), fk_all(q0, ANYMAL_B)), 0.02))
    _state(node, 0.02, q0, p_base)
    refused = [e["reason"] for e in sent["status"][-1]["events"] if e["event"] == "plan_refused"]
    assert refused == ["the start-up survey is still running"]
    _state(node, 3.02, q0, p_base)
    last = sent["status"][-1]
    assert (last["phase"], last["busy"]) == ("idle", False)
    assert [e["event"] for e in last["events"]] == ["survey_done"]


def _hdr(stamp, frame_id: str = "odom"):
    from std_msgs.msg import Header

    return Header(stamp=stamp, frame_id=frame_id)


def test_node_refuses_malformed_plans_holds_stance_and_keeps_commanding(controller_node):
    node, sent = controller_node
    q0 = ANYMAL_B.nominal_joint_positions()
    p_base = np.array([1.0, 0.0, 0.5])
    _state(node, 0.01, q0, p_base)
    assert len(sent["cmd"]) == 1 and sent["status"][-1]["ready"] is True
    feet = feet_in_odom(p_base, np.eye(3), fk_all(q0, ANYMAL_B))
    bad = []
    for mutate in (lambda m: m.poses.pop(), lambda m: setattr(m.poses[0].position, "x", math.nan),
                   lambda m: setattr(m.header, "frame_id", "base")):
        msg = cv.plan_msg(feet + [0.1, 0.0, 0.0], 0.01)
        mutate(msg)
        bad.append(msg)
        node._on_plan(msg)
    for k in range(2, 40):
        _state(node, 0.01 * k, q0, p_base)
    assert len(sent["cmd"]) == 39  # one command per state stamp, malformed plans or not
    assert node.plans_refused == 3 and not node.ctrl.busy
    refused = [e["reason"] for s in sent["status"] for e in s["events"] if e["event"] == "plan_refused"]
    assert refused == ["poses has 3 entries, expected 4 (LF RF LH RH)", "poses[0].position.x (LF) is nan",
                       "header.frame_id is 'base', expected 'odom'"]
    last = sent["status"][-1]
    assert (last["phase"], last["busy"], last["plans_refused"]) == ("idle", False, 3)
    # Holding the stance: the commands stay at the standing posture.
    np.testing.assert_allclose(sent["cmd"][-1].position, q0, atol=1e-6)
    assert list(sent["cmd"][-1].name) == list(JOINT_NAMES)
    # A good plan is accepted after all and starts the first leg's base shift.
    node._on_plan(cv.plan_msg(feet + [0.1, 0.0, 0.0], 0.4))
    _state(node, 0.40, q0, p_base)
    _state(node, 0.45, q0, p_base)  # the next periodic status (every 0.1 s: the last was at 0.31 s)
    assert node.ctrl.busy and sent["status"][-1]["phase"] == "shift" and sent["status"][-1]["set_index"] == 0


def test_node_takes_its_terrain_from_the_map_at_each_set_and_none_from_a_stale_one(controller_node):
    """swing_controller_node reads no world: at an accepted set its height_fn is the staircase
    fitted to the newest /elevation_map (floor 0 up to x 1.6, a 0.17 m tread beyond); a map
    older than map_timeout_s (1.5 s) leaves the set without terrain."""
    from builtin_interfaces.msg import Time

    from elevation_map.conversions import map_to_pointcloud2

    node, sent = controller_node
    assert not node.has_parameter("suite") and not node.has_parameter("world")
    q0 = ANYMAL_B.nominal_joint_positions()
    p_base = np.array([1.0, 0.0, 0.5])
    _state(node, 0.01, q0, p_base)
    feet = feet_in_odom(p_base, np.eye(3), fk_all(q0, ANYMAL_B))
    x = -1.0 + (np.arange(200) + 0.5) * 0.02  # cell centres, the map's x_min -1.0 (centre x 1.0)
    E = np.repeat(np.where(x < 1.6, 0.0, 0.17)[:, None], 200, axis=1).astype(np.float32)
    node._on_map(map_to_pointcloud2(E, np.zeros_like(E), -1.0, -2.0, 0.02, Time(sec=0)))
    node._on_plan(cv.plan_msg(feet + [0.05, 0.0, 0.0], 0.01))
    fn = node.ctrl.height_fn
    assert node.ctrl.busy and fn is not None  # the up-edge a cell into the row [1.60, 1.62): at 1.62
    np.testing.assert_allclose(fn(np.array([1.0, 1.61, 1.63, 3.0]), np.zeros(4)), [0.0, 0.0, 0.17, 0.17], atol=1e-6)
    node.ctrl.plan = None  # the set ended (no touchdown comes in this fake state: ended by hand)
    _state(node, 2.0, q0, p_base)  # the map is now 2.0 s old
    node._on_plan(cv.plan_msg(feet, 2.0))
    assert node.ctrl.height_fn is None and node.terrain.misses["stale_map"] == 1 and node.terrain.fits == 1


# ---------------------------------------------------------------------- footstep_policy_node
SMOKE = __import__("os").path.join(
    __import__("os").path.dirname(__file__), "..", "..", "..", "..", "worlds", "smoke.yaml"
)


def _gait_status(t, busy=False, completed=0):
    return String(data=json.dumps({"t": t, "ready": True, "phase": "swing" if busy else "idle", "busy": busy,
                                   "completed_sets": completed, "events": []}))


def test_policy_node_plans_once_per_slow_set_and_traces_it(tmp_path):
    """footstep_policy_node (footstep mode, the shipped GAIL policy) on a flat map: a plan on the
    first idle status, none on the idle statuses that queued before it was published (no duplicate
    for the controller to refuse), a retry 2 s of sim after the first status received after it;
    each published set is traced (its targets, map, feet, the safety layer's outcome, act() time)."""
    from gail_footstep.nodes.footstep_policy_node import FootstepPolicyNode

    rclpy.init(
        args=["--ros-args", "-p", "policy:=gail", "-p", f"suite:={SMOKE}", "-p", f"trace_dir:={tmp_path / 'trace'}"]
    )
    try:
        node = FootstepPolicyNode()
        plans = []
        node.pub_plan.publish = plans.append
        q = np.asarray(ANYMAL_B.nominal_joint_positions(), dtype=float)
        node.q, node.p_base, node.q_base = q, np.array([0.9, 0.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0])
        node.map = (np.zeros((200, 200)), (0.9, 0.0), 10.0)
        ns = 1_000_000_000
        node._on_status(_gait_status(10.0), {"received_timestamp": 1 * ns})  # long before any publish
        assert len(plans) == 1 and node.trigger.sent == 1
        published = node.trigger.sent_ns
        node._on_status(_gait_status(12.5), {"received_timestamp": published - 1})  # queued meanwhile
        assert len(plans) == 1 and node.trigger.stale_statuses == 1
        node._on_status(_gait_status(12.6), {"received_timestamp": published + 1})
        node._on_status(_gait_status(14.5), {"received_timestamp": published + 2})
        assert len(plans) == 1  # 1.9 s idle after the publish
        node.map = (node.map[0], node.map[1], 14.6)  # a fresh map (map_timeout_s)
        node._on_status(_gait_status(14.7), {"received_timestamp": published + 3})
        assert len(plans) == 2  # 2.1 s: lost or refused, sent again
        files = sorted((tmp_path / "trace").glob("set_*.npz"))
        assert [f.name for f in files] == ["set_00001.npz", "set_00002.npz"]
        tr = np.load(files[0])
        p, _ = cv.plan_to_array(plans[0])
        np.testing.assert_allclose(tr["targets"], p, atol=1e-9)
        np.testing.assert_allclose(tr["p_feet"], feet_in_odom(node.p_base, np.eye(3), fk_all(q, ANYMAL_B)), atol=1e-12)
        assert tr["map_elevation"].shape == (200, 200) and float(tr["t"]) == 10.0 and float(tr["act_s"]) > 0.0
        assert set(tr["safety"].tolist()) <= {"passed", "chosen", "held", "unverified"}
        assert len(tr["safety"]) == 1  # one outcome per set
        # A trace directory that cannot be written: logged, tracing stops, the node plans on.
        node.trace_dir = str(tmp_path / "not_a_dir.txt")
        (tmp_path / "not_a_dir.txt").write_text("x")
        node.map = (node.map[0], node.map[1], 19.9)
        node._on_status(_gait_status(20.0, completed=1), {"received_timestamp": node.trigger.sent_ns + 1})
        assert len(plans) == 3 and node.trace_dir == ""
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_policy_node_reads_no_world_and_stops_at_its_goal_parameter():
    """footstep_policy_node has no suite or world parameter (its terrain is the map); with the base
    past goal_x_m it plans nothing and reports done. The runner gives a policy the course's goal
    and the expert the world."""
    from gail_footstep.closed_loop import course_goal_x
    from gail_footstep.nodes.footstep_policy_node import FootstepPolicyNode
    from gail_footstep.nodes.ros_runner import expert_planner, planner_params, policy_planner
    from sim_bridge.physics.runner import resolve_world
    from sim_bridge.worlds.geometry import TerrainGeometry

    rclpy.init(args=["--ros-args", "-p", "policy:=gail", "-p", "goal_x_m:=0.5"])
    try:
        node = FootstepPolicyNode()
        assert not node.has_parameter("suite") and not node.has_parameter("world")
        assert node.get_parameter("goal_x_m").value == 0.5
        plans, statuses = [], []
        node.pub_plan.publish = plans.append
        node.pub_status.publish = statuses.append
        node.q = np.asarray(ANYMAL_B.nominal_joint_positions(), dtype=float)
        node.p_base, node.q_base = np.array([0.9, 0.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0])
        node.map = (np.zeros((200, 200)), (0.9, 0.0), 10.0)
        node._on_status(_gait_status(10.0), {"received_timestamp": 1})
        assert not plans and node.trigger.done
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    geometry = TerrainGeometry.from_spec(resolve_world(SMOKE, ""))
    where = {"suite": SMOKE, "world": "smoke_updown"}
    assert planner_params(policy_planner("gail"), where, geometry) == {"goal_x_m": course_goal_x(geometry),
                                                                       "policy": "gail"}
    assert planner_params(expert_planner(), where, geometry) == where


def test_sim_start_gate_waits_for_commander_mapper_and_recorder():
    """sim_node's first step waits for the joints' commander and the mapper; a recorder's gate
    (sim_params) is added, not swapped in; the mapper's can be turned off."""
    from gail_footstep.nodes.ros_runner import NodeSpec, RosEpisodeConfig, expert_planner, sim_start_gate

    assert sim_start_gate(expert_planner(), RosEpisodeConfig()) == "controller_ready,mapper_ready"
    joint = NodeSpec("gail_footstep", "footstep_policy_node", joint_commands=True)
    assert sim_start_gate(joint, RosEpisodeConfig()) == "policy_ready,mapper_ready"
    rec = RosEpisodeConfig(sim_params={"start_gate_topic": "/recorder_ready"}, mapper_params={"ready_topic": ""})
    assert sim_start_gate(expert_planner(), rec) == "controller_ready,/recorder_ready"


def test_the_runners_graph_is_the_demo_launch_files_with_the_episodes_parameters_on_top():
    """nodes.ros_runner.graph_specs reads launch/demo.launch.yaml: its nodes in its order, its
    parameters file and use_sim_time, expert:= and joint_mode:= choosing the nodes; the runner's
    values win over the file's (graph.yaml paces sim_node at 1.0, the runner at 0)."""
    from ament_index_python.packages import get_package_share_directory

    from gail_footstep.closed_loop import course_goal_x
    from gail_footstep.nodes.ros_runner import (NodeSpec, RosEpisodeConfig, expert_planner, graph_specs,
                                                policy_planner)
    from sim_bridge.physics.runner import resolve_world
    from sim_bridge.worlds.geometry import TerrainGeometry

    geometry = TerrainGeometry.from_spec(resolve_world(SMOKE, ""))
    where = {"suite": SMOKE, "world": "smoke_updown"}
    params_file = os.path.join(get_package_share_directory("gail_footstep"), "config", "graph.yaml")
    config = RosEpisodeConfig(controller_params={"support_margin_m": 0.05})
    expert = graph_specs(expert_planner(), config, where, geometry)
    assert [s.executable for s in expert] == ["sim_node", "elevation_mapping_node", "swing_controller_node",
                                              "expert_planner_node"]
    sim, mapper, controller, planner = expert
    assert sim.params["real_time_factor"] == 0.0 and sim.params["lockstep"] is True and sim.node_name == ""
    assert sim.params["start_gate_topic"] == "controller_ready,mapper_ready" and sim.params["world"] == "smoke_updown"
    assert all(s.ros_args == ("--params-file", params_file) for s in expert)
    assert "use_sim_time" not in sim.params and all(s.params["use_sim_time"] is True for s in expert[1:])
    assert controller.params == {"use_sim_time": True, "support_margin_m": 0.05}  # no world for the controller
    assert planner.params == {"use_sim_time": True, **where} and mapper.nice == sim.nice == 10
    policy = graph_specs(policy_planner("gail", safety="verifier"), config, where, geometry)
    assert [s.executable for s in policy][-1] == "footstep_policy_node"
    assert policy[-1].params == {"use_sim_time": True, "policy": "gail", "safety": "verifier",
                                 "goal_x_m": course_goal_x(geometry)}
    joint = graph_specs(NodeSpec("gail_footstep", "footstep_policy_node", {"policy": "gail-joint"},
                                 joint_commands=True), config, where, geometry)
    assert [s.executable for s in joint] == ["sim_node", "elevation_mapping_node", "footstep_policy_node"]
    assert joint[0].params["start_gate_topic"] == "policy_ready,mapper_ready"
    # a person plans: launch/teach.launch.yaml, teach_node given its page's values and no world or goal
    teach = graph_specs(NodeSpec("gail_footstep", "teach_node", {"port": 9001}, node_name="teach_node"), config,
                        where, geometry)
    assert [s.executable for s in teach] == ["sim_node", "elevation_mapping_node", "swing_controller_node",
                                             "teach_node"]
    assert teach[-1].params == {"use_sim_time": True, "host": "127.0.0.1", "port": 9001, "token": ""}
    assert teach[0].params["world"] == "smoke_updown" and teach[2].params == controller.params
    with pytest.raises(ValueError, match="none of the launch files' planners"):
        graph_specs(NodeSpec("my_pkg", "my_planner"), config, where, geometry)
