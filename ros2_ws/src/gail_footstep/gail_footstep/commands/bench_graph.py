"""`gail-footstep bench --only graph`: the whole graph in lockstep, and where a tick's wall time goes.

The demo world (smoke.yaml's smoke_updown) runs through the ROS graph as `evaluate --via ros`
runs it (every node its own process, lockstep, real_time_factor 0, the scripted expert planning)
for `sim_seconds` of sim time from the controller's first ready status; a subscriber in this
process takes /clock and /diagnostics. Then, in the same run and on one core, the physics core
alone on the same world (sim_bridge.bench.bench_sim_core, every sensor at its rate), and the
graph's cores in this process with no ROS: `evaluate --via inproc`'s loop with the laser scanning
at its rate (evaluation.inproc, its TICK_STAGES profiled), for the same sim time.

    graph_rtf           sim seconds per wall second over the episode's last (1 - warmup) part,
                        from the /clock stamps received here
    graph_physics_rtf   the physics core alone, same world, same run
    graph_rtf_ratio     graph_rtf / graph_physics_rtf (1 = the graph costs nothing over physics)
    graph_inproc_rtf    sim seconds per wall second of the in-process episode (the expert's
                        planning included, which the graph runs beside the ticks)
    graph_ceiling_rtf   10 ms / (state + controller + physics) per in-process tick: the stages
                        lockstep makes serial, so no transport runs the graph faster
                        (evaluation.inproc.TICK_STAGES)
    inproc_<stage>_ms   the in-process loop's mean wall time per tick of each stage
    tick_<node>_<stage>_ms   each node's mean wall time per state tick of each stage
                        (sim_node.TICK_STAGES, swing_controller_node.TICK_STAGES) from its last
                        /diagnostics tick profile; tick_wall_ms = 10 ms of sim / graph_rtf

The graph's nodes are not pinned: the bench process's one-core affinity is lifted while they
start, so they share every core as in `evaluate --via ros`.
"""

from __future__ import annotations

import os
import time


def bench_graph(sim_seconds: float = 40.0, warmup: float = 0.25) -> dict[str, float]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from gail_footstep.nodes.ros_runner import RosEpisodeConfig, expert_planner, run_episode_ros
    from sim_bridge import topics as T
    from sim_bridge.bench import bench_sim_core
    from sim_bridge.nodes.spinner import Spinner
    from sim_bridge.worlds.spec import resolve_suite_path

    suite, world = resolve_suite_path("smoke.yaml"), "smoke_updown"
    domain = 1 + (os.getpid() * 17) % 101
    saved_env = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    if affinity is not None:
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    clock: list[tuple[float, float]] = []
    profiles: dict[str, dict[str, str]] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.endswith("/tick_profile"):
                profiles[st.name.split("/")[-2]] = {kv.key: kv.value for kv in st.values}

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("bench_graph_observer", context=ctx)
        node.create_subscription(Clock, T.CLOCK.rel, lambda m: clock.append(
            (time.monotonic(), m.clock.sec + 1e-9 * m.clock.nanosec)), 1000)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        with Spinner(executor, period_s=0.02, name="bench_graph"):
            record, _ = run_episode_ros(suite, world, RosEpisodeConfig(max_sim_time_s=sim_seconds),
                                        planner=expert_planner(), log=lambda *_: None)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if affinity is not None:
            os.sched_setaffinity(0, affinity)
    if record["fell"]:
        raise RuntimeError(f"bench graph: the robot fell on {world}")
    if len(clock) < 10:
        raise RuntimeError(f"bench graph: only {len(clock)} /clock messages received")
    t_end_sim = clock[-1][1]
    t_from = clock[0][1] + warmup * (t_end_sim - clock[0][1])
    window = [c for c in clock if c[1] >= t_from]
    (w0, s0), (w1, s1) = window[0], window[-1]
    graph_rtf = (s1 - s0) / (w1 - w0)
    physics = bench_sim_core(sim_seconds=10.0, repeats=1, suite=suite, world=world)["sim_rtf"]
    out = {"graph_rtf": graph_rtf, "graph_physics_rtf": physics, "graph_rtf_ratio": graph_rtf / physics,
           "tick_wall_ms": 10.0 / graph_rtf, **lockstep_ceiling(suite, world, sim_seconds)}
    for name, values in sorted(profiles.items()):
        for key, value in values.items():
            if key.endswith(" mean_ms"):
                out[f"tick_{name}_{key.split()[0]}_ms"] = float(value)
    return out


def lockstep_ceiling(suite, world: str, sim_seconds: float) -> dict[str, float]:
    """The graph's cores in one process, no ROS (module doc): graph_inproc_rtf, graph_ceiling_rtf
    and inproc_<stage>_ms, from one in-process episode of the expert on `world`."""
    from gail_footstep.evaluation.inproc import TICK_STAGES, EpisodeConfig, run_episode_inproc
    from sim_bridge.physics.runner import resolve_world
    from sim_bridge.physics.simulator import SimConfig
    from sim_bridge.profiling import StageTimes

    episode = EpisodeConfig(max_sim_time_s=sim_seconds)
    profile = StageTimes(TICK_STAGES)
    t0 = time.perf_counter()
    record, _ = run_episode_inproc(resolve_world(str(suite), world), episode,
                                   sim_config=SimConfig(),  # the laser on, as sim_node has it
                                   on_scan=lambda sim: sim.laser_scan(), profile=profile)
    wall = time.perf_counter() - t0
    if record["fell"]:
        raise RuntimeError(f"bench graph: the robot fell on {world} in process")
    means = {stage: mean for stage, (mean, _p95) in profile.summary().items()}
    serial_ms = sum(means[s] for s in ("state", "controller", "physics"))
    tick_ms = 1e3 / episode.control_rate_hz
    out = {"graph_inproc_rtf": profile.ticks * tick_ms * 1e-3 / wall, "graph_ceiling_rtf": tick_ms / serial_ms}
    out.update({f"inproc_{stage}_ms": ms for stage, ms in means.items()})
    return out
