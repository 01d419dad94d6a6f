"""The main job (`make demo`): the whole ROS graph climbs a staircase of worlds/test.yaml, up and down
(by default the suite's up-landing-down world with the lowest rise; `--world` picks another).

sim_node, elevation_mapping_node, swing_controller_node, the footstep planner (footstep_policy_node
with the shipped GAIL policy by default; `--policy expert|bc|PATH` picks another) and demo_recorder
run as separate processes on sim time (nodes/ros_runner.py, sim_node in lockstep). Written to OUT/:

  bag/               the episode as a rosbag2 (MCAP) bag: every topic, byte for byte
  evaluation.json    the episode's metrics, in the `gail-footstep evaluate` format (+ "expert_inproc":
                     the expert's record on the same world, run in-process, when a policy drives)
  footsteps.png      the terrain's side profile with every touchdown (the report's Figure 8): the
                     policy's filled, the expert's (same world, in-process) hollow
  elevation_map.png  the last /elevation_map in the bag (top view; unknown cells magenta)
  climb.gif          a headless video replayed from the bag (viz/replay.py)
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
from tqdm import tqdm

from gail_footstep.commands.outdir import OutDirError, claim_for
from gail_footstep.evaluation.metrics import summarize
from gail_footstep.evaluation.plots import plot_side_profile
from gail_footstep.nodes.ros_runner import (
    RosEpisodeConfig,
    demo_recorder,
    expert_planner,
    policy_planner,
    run_episode_ros,
)
from gail_footstep.nodes.demo_recorder import RecorderNodeConfig
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import load_suite, resolve_suite_path


def pick_world(suite, name: str | None):
    """The named world, else the suite's up-and-down world with the lowest rise (a demo should show
    the whole climb; `--world` picks any other)."""
    if name:
        return suite.world(name)

    def rises(world):
        return [seg.rise for seg in world.segments if hasattr(seg, "rise")]

    up_down = [w for w in suite.worlds if any(r > 0 for r in rises(w)) and any(r < 0 for r in rises(w))]
    if not up_down:
        return suite.worlds[0]
    return min(up_down, key=lambda w: max(abs(r) for r in rises(w)))


def run_demo(args) -> int:
    t0 = time.perf_counter()
    # Before anything runs: a folder that is not the demo's own is refused (OutDirError, one line
    # from the CLI), and nothing in it is deleted.
    out = claim_for(args, "demo", replace=True)
    taken = [name for name in ("bag", "logs") if (out / name).exists()]
    if taken:  # only in a folder taken with --force: the demo overwrites no one's folders
        raise OutDirError(f"--out {out}: {', '.join(taken)} already there and not the demo's")
    suite_path = str(resolve_suite_path(args.suite))
    suite = load_suite(suite_path)
    world = pick_world(suite, args.world)
    geometry = TerrainGeometry.from_spec(world)
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))  # a graph of its own
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    (out / "logs").mkdir()
    safety = args.safety
    planner = expert_planner() if args.policy == "expert" else policy_planner(args.policy, safety=safety)
    print(f"[demo] world '{world.name}' of {suite_path}: {len(geometry.risers)} steps, "
          f"{geometry.x_end:.1f} m long, planner {args.policy}; nodes as processes, logs in {out / 'logs'}")
    goal_x = round(float(geometry.final_flat.x_start) + 0.5, 1)  # "traversed": 0.5 m into the final flat
    bar = tqdm(
        total=goal_x,
        desc="base x",
        unit="m",
        mininterval=1.0,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} m [{elapsed}{postfix}]",
    )

    def progress(mon) -> None:
        x = round(min(mon.progress_x_m, goal_x), 1)
        if x > bar.n:
            bar.set_postfix_str(f"sim {mon.sim_time_s:.0f} s, {len(mon.touchdowns)} touchdowns", refresh=False)
            bar.update(x - bar.n)

    # sim_node's first step also waits for the recorder (ros_runner.sim_start_gate): the bag holds
    # the episode from its first step.
    config = RosEpisodeConfig(max_sim_time_s=args.max_sim_time, log_dir=str(out / "logs"),
                              sim_params={"start_gate_topic": RecorderNodeConfig.ready_topic})
    record, mon = run_episode_ros(
        suite_path, world.name, config, planner=planner,
        extra_nodes=[demo_recorder(str(out / "bag"), suite=suite_path, world=world.name)],
        log=tqdm.write, on_progress=progress,
    )
    bar.close()
    summary = summarize([record], [t["edge_distance_m"] for t in mon.touchdowns])
    evaluation = {"suite": suite.name, "policy": args.policy, "via": "ros", "worlds": [record], "summary": summary,
                  "safety": safety if args.policy != "expert" else "-"}
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2))
    status = "traversed" if record["traversed"] else ("fell" if record["fell"] else "did not traverse")
    reference = None
    if args.policy != "expert":  # the expert's footholds on the same world, for the plot (in-process, ~30 s)
        from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc

        print(f"[demo] the expert on {world.name} in-process, for the footstep plot's reference footholds")
        expert_record, expert_mon = run_episode_inproc(world, EpisodeConfig(max_sim_time_s=args.max_sim_time))
        reference = expert_mon.touchdowns
        evaluation["expert_inproc"] = expert_record
        (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2))
    plot_side_profile(geometry, mon.touchdowns, str(out / "footsteps.png"),
                      f"{world.name}: {args.policy} (filled) {status}" + ("; expert (hollow)" if reference else ""),
                      reference=reference, labels=(args.policy if reference else "", "expert"))

    from elevation_map.core.config import ElevationMapConfig
    from gail_footstep.data.bagread import read_bag
    from gail_footstep.viz.maps import plot_elevation_map
    from gail_footstep.viz.replay import VideoConfig, render_episode_gif

    bag = read_bag(out / "bag", mode="footstep")
    if len(bag.map_elevation):
        # The map at the top of the climb: the steps down ahead are in it, seen from above.
        k = int(
            np.argmin(np.abs(bag.map_centre_xy[:, 0] - 0.5 * (geometry.final_flat.x_start + geometry.first_flat.x_end)))
        )
        i = int(np.searchsorted(bag.t_odom, bag.t_map[k]))
        plot_elevation_map(
            bag.map_elevation[k],
            bag.map_centre_xy[k],
            ElevationMapConfig().resolution_m,
            str(out / "elevation_map.png"),
            f"/elevation_map at t = {bag.t_map[k]:.0f} s (grey: unknown)",
            bag.p_odom_base[min(i, len(bag.t_odom) - 1), :2],
        )
    frames = render_episode_gif(
        world, bag.t_odom, bag.p_odom_base, bag.q_odom_base, bag.t_joints, bag.q_joints, out / "climb.gif",
        VideoConfig(frame_period_s=args.frame_period),
    )
    print(f"[demo] {world.name}: {status}; ascended={record['ascended']} descended={record['descended']} "
          f"fell={record['fell']} touchdowns={record['touchdowns']} min edge distance "
          f"{record['min_edge_distance_m']} m; {record['sim_time_s']:.0f} s sim in {record['wall_time_s']:.0f} s wall")
    from rosbags.rosbag2 import Reader

    with Reader(out / "bag") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    print(
        f"[demo] bag: {sum(counts.values())} messages on {len(counts)} topics "
        f"({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))})"
    )
    for name in ("bag", "evaluation.json", "footsteps.png", "elevation_map.png", "climb.gif"):
        print(f"[demo] wrote {out / name}" + (f" ({frames} frames)" if name == "climb.gif" else ""))
    print(f"[demo] done in {time.perf_counter() - t0:.0f} s wall")
    return 0 if record["traversed"] else 1
