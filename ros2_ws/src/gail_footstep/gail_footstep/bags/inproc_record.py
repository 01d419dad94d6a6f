"""One expert episode recorded straight to a rosbag2 bag, in one process (core: no rclpy).

The cores the ROS graph runs (Simulator with its laser, StepController, ExpertPlanner via
gail_footstep.evaluation.inproc, and elevation_map's ElevationMap fed every scan) with their outputs
serialised by rosbags' ROS2_JAZZY typestore on the graph's topics and types:
  /clock, /joint_states, /contact_forces/<LEG>, /odom   every control tick (100 Hz of sim time)
  /scan                                               scan_rate_hz (40 Hz), when record_scan
  /elevation_map                                      map_rate_hz (default 1 Hz: a footstep decision
                                                      needs one map per set of steps, about 1 s)
  /gait_status                                        every control tick with controller events (the
                                                      swing_controller_node's JSON body,
                                                      gail_footstep.gait.status; its set_complete
                                                      events delimit the dataset's sets of steps)
Bag timestamps and header stamps are sim time. Not recorded here: /footstep_plan (the dataset does
not need it). This is `gail-footstep record --via inproc`, the fast alternative
to recording through the ROS graph (--via ros, the default); the simulator topics and types are the
same.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from elevation_map.core import ElevationMap, ElevationMapConfig
from gail_footstep.bags.recorder import TYPESTORE, BagRecorder, RecorderConfig
from gail_footstep.gait.status import gait_status_json
from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc
from sim_bridge import topics as T
from sim_bridge.physics.simulator import SimConfig
from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES

M = TYPESTORE.types
TOPICS = {
    t.name: t.type
    for t in (T.CLOCK, T.JOINT_STATES, *T.CONTACT_FORCES, T.ODOM, T.SCAN, T.ELEVATION_MAP, T.GAIT_STATUS)
}
"""What an in-process recording writes, by name (sim_bridge.topics), in the order of its connections."""


@dataclass(frozen=True)
class RecordConfig:
    """What an in-process recording writes."""

    map_rate_hz: float = 1.0
    """Elevation maps per second of sim time [Hz] (one 200 x 200 map is 640 KB before compression)."""
    record_scan: bool = True
    """Also record /scan (1081 ranges, 40 Hz)."""
    max_sim_time_s: float = 240.0
    """Episode limit [s of sim time]."""

    def __post_init__(self) -> None:
        if not self.map_rate_hz > 0.0:
            raise ValueError(f"map_rate_hz: must be > 0, got {self.map_rate_hz}")
        if not self.max_sim_time_s > 0.0:
            raise ValueError(f"max_sim_time_s: must be > 0, got {self.max_sim_time_s}")


def _time(t_s: float):
    ns = int(round(t_s * 1e9))
    return M["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t_s: float, frame: str):
    return M["std_msgs/msg/Header"](stamp=_time(t_s), frame_id=frame)


def _v3(v) -> object:
    return M["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def cloud_msg(t_s: float, emap: ElevationMap):
    """The mapper's organised PointCloud2 layout (x y z variance float32, rows along x)."""
    x, y = emap.cell_centres()
    n_r, n_c = len(x), len(y)
    pts = np.empty((n_r, n_c, 4), np.float32)
    pts[..., 0] = x[:, None]
    pts[..., 1] = y[None, :]
    pts[..., 2] = emap.elevation
    pts[..., 3] = emap.variance
    fields = [
        M["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=7, count=1)
        for i, n in enumerate(("x", "y", "z", "variance"))
    ]
    return M["sensor_msgs/msg/PointCloud2"](
        header=_header(t_s, "odom"), height=n_r, width=n_c, fields=fields, is_bigendian=False,
        point_step=16, row_step=16 * n_c, data=np.frombuffer(pts.tobytes(), np.uint8), is_dense=False,
    )


def record_episode(world, out: Path, seed: int, metadata: dict, config: RecordConfig = RecordConfig(),
                   recorder_config: RecorderConfig = RecorderConfig()) -> tuple[dict, dict[str, int]]:
    """Run the expert on `world` with laser seed `seed`, writing the bag `out`; (record, counts)."""
    topics = dict(TOPICS) if config.record_scan else {k: v for k, v in TOPICS.items() if k != T.SCAN.name}
    rec = BagRecorder(out, topics, {**metadata, "seed": seed}, recorder_config)
    emap = ElevationMap(ElevationMapConfig())
    state = {"next_scan": 0.0, "next_map": 0.0, "angles": None}
    zeros12 = np.zeros(12)
    cov = np.zeros(36)

    def write(topic: str, t_s: float, msg) -> None:
        rec.write(topic, int(round(t_s * 1e9)), TYPESTORE.serialize_cdr(msg, topics[topic]))

    def on_tick(sim, ctrl, events) -> None:
        t = sim.time_s
        write(T.CLOCK.name, t, M["rosgraph_msgs/msg/Clock"](clock=_time(t)))
        if events:
            body = gait_status_json(ctrl.status(), t, ctrl.p_world_stance is not None, events, 0)
            write(T.GAIT_STATUS.name, t, M["std_msgs/msg/String"](data=body))
        q, qd, tau = sim.joint_state()
        write(
            T.JOINT_STATES.name,
            t,
            M["sensor_msgs/msg/JointState"](
                header=_header(t, ""),
                name=list(JOINT_NAMES),
                position=np.ascontiguousarray(q, float),
                velocity=np.ascontiguousarray(qd, float),
                effort=np.ascontiguousarray(tau if tau is not None else zeros12, float),
            ),
        )
        for topic, leg, f in zip(T.CONTACT_FORCES, LEG_NAMES, sim.foot_contact_forces()):
            wrench = M["geometry_msgs/msg/Wrench"](force=_v3((0.0, 0.0, f)), torque=_v3((0.0, 0.0, 0.0)))
            write(
                topic.name,
                t,
                M["geometry_msgs/msg/WrenchStamped"](header=_header(t, f"{leg}_FOOT"), wrench=wrench),
            )
        p, qb = sim.base_pose()
        v, w = sim.base_twist()
        pose = M["geometry_msgs/msg/Pose"](
            position=M["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=M["geometry_msgs/msg/Quaternion"](
                x=float(qb[0]), y=float(qb[1]), z=float(qb[2]), w=float(qb[3])
            ),
        )
        R = sim.T_world_base()[:3, :3]  # twist in the base frame (as sim_node publishes it)
        twist = M["geometry_msgs/msg/Twist"](linear=_v3(R.T @ v), angular=_v3(R.T @ w))
        write(T.ODOM.name, t, M["nav_msgs/msg/Odometry"](
            header=_header(t, "odom"), child_frame_id="base",
            pose=M["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=M["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov)))
        if t + 1e-9 >= state["next_scan"]:
            state["next_scan"] += 1.0 / sim.laser_config.rate_hz
            lc = sim.laser_config
            if state["angles"] is None:
                state["angles"] = lc.angles()
            ranges = sim.laser_scan()
            emap.move_to(float(p[0]), float(p[1]))
            emap.fuse_scan(ranges, state["angles"], sim.T_world_laser(), t)
            if config.record_scan:
                write(T.SCAN.name, t, M["sensor_msgs/msg/LaserScan"](
                    header=_header(t, "laser"), angle_min=float(lc.angle_min), angle_max=float(lc.angle_max),
                    angle_increment=float(lc.angle_increment), time_increment=0.0, scan_time=1.0 / lc.rate_hz,
                    range_min=float(lc.range_min_m), range_max=float(lc.range_max_m),
                    ranges=np.ascontiguousarray(ranges, np.float32), intensities=np.zeros(0, np.float32)))
        if t + 1e-9 >= state["next_map"]:
            state["next_map"] += 1.0 / config.map_rate_hz
            write(T.ELEVATION_MAP.name, t, cloud_msg(t, emap))

    try:
        sim_config = replace(SimConfig(), seed=int(seed), laser_enabled=True)
        record, _mon = run_episode_inproc(
            world, EpisodeConfig(max_sim_time_s=config.max_sim_time_s), sim_config=sim_config, on_tick=on_tick
        )
    finally:
        rec.close()
    return record, dict(rec.counts)
