"""`gail-footstep evaluate`: run a policy on every world of a suite and write the metrics JSON.

    gail-footstep evaluate --suite worlds/test.yaml --policy expert --json OUT [--plots DIR]
                           [--via inproc|ros|fast] [--worlds NAME ...] [--max-sim-time S]
                           [--real-time-factor R] [--episodes N [--seed S]] [--jobs N]
                           [--log-dir DIR] [--trace-dir DIR] [--controller-terrain world|map]

--via inproc (the default here, for speed) runs the cores in this process
(gail_footstep.evaluation.inproc); --via ros starts, per world, sim_node, elevation_mapping_node,
swing_controller_node and the planner (expert_planner_node, or footstep_policy_node for a policy)
as processes on sim time and monitors the episode from this process
(gail_footstep.nodes.ros_runner); a joint-mode policy file runs without swing_controller_node
(footstep_policy_node commands the joints itself). --via fast runs the kinematic fast footstep
env (gail_footstep.learning.fast_eval; no dynamics, an infeasible set ends the episode) with the
expert or a policy file; --via inproc with a policy file runs it with an in-process mapper
(gail_footstep.learning.envs.physics). All feed the same EpisodeMonitor, so the per-world records and the
summary have the same keys and definitions. JSON: {"suite", "policy",
"via", "worlds": [per-world records], "summary": {...}} (gail_footstep.evaluation.metrics).

The swing controller's terrain (riser checks, swing apexes, the base's height floor): through
the graph always the robot's map (swing_controller_node fits a staircase to /elevation_map at
each set); in process the exact geometry unless --controller-terrain map (then the in-process map,
fitted the same way; the expert then runs in the in-process mapper's loop too).

--episodes N runs each world N times, episode 0 from the suite's start pose and episodes 1..N-1
from start poses jittered by up to 5 cm and 0.05 rad (evaluation/episodes.py, seeded by --seed):
one episode per world is a single draw of a chaotic system. Through the graph (--via ros) a
jittered episode's nodes read a one-world copy of the suite with that start. Each record then
carries "episode" and "start" ([x, y, yaw]); the summary's rates are over all N x worlds
episodes, and it adds "episodes" and per-world "traversed_per_world" counts.

--jobs N runs N episodes at once, each in a process of its own (spawned; every episode builds its
own simulator, so a record does not depend on which process ran it or on what ran before it
there); the JSON lists the records in the same order as with --jobs 1. Through the graph (--via
ros) each worker's graphs run in a ROS domain of their own (parallel.ros_domain_for_worker), so N graphs
run at once on one machine without hearing each other. --ray [ADDRESS] runs the episodes as Ray
tasks instead (commands/parallel.py; a local instance of --jobs CPUs, or a running cluster): the
same order and records, a ROS domain per job (parallel.ray_domain).

--safety verifier|none (a policy): its proposals through the veto-only verifier (learning.safety),
or the policy alone. Each record of a policy carries "safety" (the layer's counts: sets passed,
chosen among the policy's samples, held, unverified; footholds changed and how far), and the
summary adds "safety_sets", "footholds_changed_fraction" and "foothold_move_median_m".

--log-dir DIR (--via ros) keeps every node's log (DIR/<world>/<executable>_*.log); --trace-dir DIR
(--via ros, a footstep policy) has footstep_policy_node write each set's map, feet, targets and
safety layer's outcome to DIR/<world>/set_NNNNN.npz (PolicyNodeConfig.trace_dir), to replay the
graph's decisions offline with FootstepPolicy.act.
"""

from __future__ import annotations

import argparse
import json
import os


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, help="suite YAML file")
    parser.add_argument(
        "--policy", default="expert",
        help="'expert', a shipped policy (gail, bc, gail-joint, bc-joint) or a policy file (RUN/policy.pt)",
    )
    parser.add_argument("--json", required=True, metavar="OUT", help="write the metrics JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write a side-profile PNG per world here")
    parser.add_argument("--via", default="inproc", choices=["inproc", "ros", "fast"],
                        help="in one process, through the ROS graph, or in the kinematic fast env")
    parser.add_argument("--worlds", nargs="+", metavar="NAME", help="only these worlds")
    parser.add_argument("--max-sim-time", type=float, default=600.0, help="sim-time limit per world [s]")
    parser.add_argument(
        "--real-time-factor", type=float, default=None,
        help="--via ros: sim_node's pacing (0 = as fast as possible; default: RosEpisodeConfig's, see ros_runner)",
    )
    parser.add_argument("--episodes", type=int, default=1,
                        help="episodes per world (episode 0: the suite's start; others jittered)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the start-pose jitter of --episodes")
    from gail_footstep.commands.parallel import add_ray_argument

    add_ray_argument(parser)
    parser.add_argument("--jobs", type=int, default=1,
                        help="episodes run at once, one process each (records keep their order; --via ros: a ROS "
                             "domain per process)")
    parser.add_argument("--safety", choices=("none", "verifier"), default="verifier",
                        help="a policy's safety layer (learning.safety): the veto-only verifier, or none (the policy "
                             "alone)")
    parser.add_argument("--log-dir", metavar="DIR", help="--via ros: keep the node logs in DIR/<world>/")
    parser.add_argument("--trace-dir", metavar="DIR",
                        help="--via ros, a footstep policy: the policy node's per-set trace in DIR/<world>/")
    parser.add_argument(
        "--controller-terrain", choices=("world", "map"), default="world",
        help="--via inproc: the swing controller's terrain, the exact geometry or (as swing_controller_node "
             "always does) a staircase fitted to the robot's map at each set",
    )
    parser.add_argument(
        "--no-lockstep", action="store_true",
        help="--via ros: let sim_node free-run instead of waiting for each control tick's command",
    )


def _planner_spec(policy: str, safety: str = "verifier"):
    """The /footstep_plan publisher of the ROS graph for --policy (the GAIL policy node plugs in here)."""
    from gail_footstep.nodes.ros_runner import expert_planner, policy_planner

    return expert_planner() if policy == "expert" else policy_planner(policy, safety=safety)


def _episode_runner(args: argparse.Namespace, suite_path: str):
    """name -> (record, EpisodeMonitor), for --via inproc or ros."""
    if args.via == "fast":
        return _fast_runner(args)
    if args.via == "inproc":
        if args.policy != "expert" or args.controller_terrain == "map":
            return _inproc_policy_runner(args)
        from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc

        config = EpisodeConfig(max_sim_time_s=args.max_sim_time)
        return lambda world: run_episode_inproc(world, config)
    from dataclasses import replace

    from gail_footstep.nodes.ros_runner import RosEpisodeConfig, run_episode_ros

    if getattr(args, "ros_domain", None) is not None:  # a pool worker: the domain its index gives it
        os.environ["ROS_DOMAIN_ID"] = str(args.ros_domain)
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))  # a graph of its own
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    config = RosEpisodeConfig(max_sim_time_s=args.max_sim_time)
    if args.real_time_factor is not None:
        config = replace(config, real_time_factor=args.real_time_factor)
    if args.no_lockstep:
        config = replace(config, lockstep=False)
    planner = _planner_spec(args.policy, args.safety)

    def run(world):
        cfg, spec = config, planner
        if args.log_dir:
            os.makedirs(os.path.join(args.log_dir, world.name), exist_ok=True)
            cfg = replace(cfg, log_dir=os.path.join(args.log_dir, world.name))
        if args.trace_dir:
            spec = replace(
                spec, params={**spec.params, "trace_dir": os.path.abspath(os.path.join(args.trace_dir, world.name))}
            )
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            # every node reads its world from a suite file: a jittered start goes in a one-world copy
            path = one_world_suite(suite_path, world, tmp)
            return run_episode_ros(path, world.name, cfg, planner=spec, log=tqdm_write)

    return run


def one_world_suite(suite_path: str, world, folder: str) -> str:
    """suite_path itself when `world` has the start the suite gives it, else a suite file in
    `folder` holding that one world of the suite with world's start (an episode's jittered start)."""
    import yaml

    from sim_bridge.worlds.spec import load_suite

    if load_suite(suite_path).world(world.name).start == world.start:
        return suite_path
    with open(suite_path) as f:
        raw = yaml.safe_load(f)
    w = next(dict(w) for w in raw["worlds"] if w["name"] == world.name)
    w["start"] = {"x": float(world.start.x), "y": float(world.start.y), "yaw": float(world.start.yaw)}
    out = os.path.join(folder, "episode.yaml")
    with open(out, "w") as f:
        yaml.safe_dump({"suite": raw["suite"], "worlds": [w]}, f, sort_keys=False)
    return out


def _fast_runner(args: argparse.Namespace):
    """--via fast: the fast footstep env on the suite, planner = expert or FootstepPolicy."""
    from gail_footstep.learning import fast_eval
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.policy import FootstepPolicy

    config = FastEnvConfig(suite_path=args.suite, max_sets=100000)
    if args.policy == "expert":
        planner = fast_eval.expert_planner
    else:
        import torch

        torch.set_num_threads(1)
        from gail_footstep.learning.policy import resolve_policy_path

        planner = fast_eval.policy_planner(
            FootstepPolicy.from_file(resolve_policy_path(args.policy), safety=args.safety)
        )

    def run(world):  # an env of this episode's WorldSpec (its start may be jittered, --episodes)
        env = FastFootstepEnv(config, worlds=[world])
        return fast_eval.run_episode_fast(env, world.name, planner, max_sim_time_s=args.max_sim_time)

    return run


def _inproc_policy_runner(args: argparse.Namespace):
    """--via inproc with a policy file: physics + controller + in-process mapper + FootstepPolicy
    (gail_footstep.learning.envs.physics.run_episode_physics)."""
    import torch

    from gail_footstep.learning.envs.physics import PhysicsEnvConfig, run_episode_physics
    from gail_footstep.learning.joint_policy import JointPolicy, policy_mode
    from gail_footstep.learning.policy import FootstepPolicy, resolve_policy_path
    from gail_footstep.learning.runners.checkpoint import load_policy

    config = PhysicsEnvConfig(suite_path=args.suite, max_sim_time_s=args.max_sim_time,
                              controller_terrain=args.controller_terrain)
    if args.policy == "expert":  # the env's expert on the exact geometry, the controller on the map
        return lambda world: run_episode_physics(world, None, config)
    torch.set_num_threads(1)
    payload = load_policy(resolve_policy_path(args.policy))
    if policy_mode(payload) == "joint":  # issue 7: the file says its mode
        from gail_footstep.learning.envs.joint_physics import JointEnvConfig, run_episode_joint

        joint_config = JointEnvConfig(suite_path=args.suite, max_sim_time_s=args.max_sim_time)
        return lambda world: run_episode_joint(world, JointPolicy(payload), joint_config)
    policy = FootstepPolicy(payload, safety=args.safety)
    return lambda world: run_episode_physics(world, policy, config)


_WORKER: dict = {}


def _worker_init(arg_dict: dict) -> None:
    """Build this process's episode runner (in the parent for --jobs 1, in each pool worker else)."""
    from sim_bridge.worlds.spec import load_suite

    args = argparse.Namespace(**arg_dict)
    if args.via == "ros" and getattr(args, "ros_domain_base", None) is not None:
        from gail_footstep.commands.parallel import pool_worker_domain

        args.ros_domain = pool_worker_domain(args.ros_domain_base, args.jobs)
    suite = load_suite(args.suite)
    _WORKER.update(args=args, suite=suite, names=list(suite.names),
                   run=_episode_runner(args, os.path.abspath(args.suite)))


def _worker_episode(job: tuple[str, int]) -> tuple[str, dict, list]:
    """(world name, episode) -> (label, record, touchdown edge distances); writes its plot."""
    from gail_footstep.evaluation.episodes import episode_world

    args, suite = _WORKER["args"], _WORKER["suite"]
    name, k = job
    world = episode_world(suite.world(name), k, _WORKER["names"].index(name), args.seed)
    rec, mon = _WORKER["run"](world)
    label = name if args.episodes == 1 else f"{name}_e{k}"
    if args.episodes > 1:
        rec = {**rec, "episode": k, "start": [world.start.x, world.start.y, world.start.yaw]}
    if args.plots:
        from gail_footstep.evaluation.plots import plot_side_profile

        status = "traversed" if rec["traversed"] else ("fell" if rec["fell"] else "not traversed")
        plot_side_profile(mon.geometry, mon.touchdowns, os.path.join(args.plots, f"{label}.png"), f"{label}: {status}")
    return label, rec, [t["edge_distance_m"] for t in mon.touchdowns]


def _ray_worker_episode(indexed_job: tuple[int, tuple[str, int]]) -> tuple[str, dict, list]:
    """A Ray task's episode: its graph (--via ros) in the job's own ROS domain (parallel.ray_domain)."""
    from gail_footstep.commands.parallel import ray_domain

    index, job = indexed_job
    os.environ["ROS_DOMAIN_ID"] = str(ray_domain(index))  # read when the episode's graph starts
    return _worker_episode(job)


def tqdm_write(text: str) -> None:
    from tqdm import tqdm

    tqdm.write(text)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from gail_footstep.evaluation.metrics import summarize, summarize_safety
    from sim_bridge.worlds.spec import WorldSpecError, load_suite, resolve_suite_path

    try:
        args.suite = str(resolve_suite_path(args.suite))  # a path, or a shipped suite's name (smoke, test.yaml)
        suite = load_suite(args.suite)
    except (FileNotFoundError, WorldSpecError) as exc:
        raise SystemExit(f"evaluate: --suite: {exc}") from None
    names = list(args.worlds) if args.worlds else list(suite.names)
    for n in names:
        try:
            suite.world(n)
        except KeyError as exc:
            raise SystemExit(f"evaluate: --worlds: {exc.args[0] if exc.args else n}") from None
    if args.episodes < 1:
        raise SystemExit(f"evaluate: --episodes must be >= 1, got {args.episodes}")
    if args.jobs < 1:
        raise SystemExit(f"evaluate: --jobs must be >= 1, got {args.jobs}")
    if (args.log_dir or args.trace_dir) and args.via != "ros":
        raise SystemExit("evaluate: --log-dir and --trace-dir need --via ros (they keep the graph's node logs and "
                         "the policy node's per-set trace)")
    if args.trace_dir and args.policy == "expert":
        raise SystemExit("evaluate: --trace-dir needs --policy PATH (footstep_policy_node writes the trace)")
    if args.ray is not None and args.plots:
        raise SystemExit("evaluate: --plots is not available with --ray (the plots would stay on the "
                         "workers)")
    # a domain per pool worker, from this process's own (or a free-looking one)
    if args.jobs > 1 and args.via == "ros" and args.ray is None:
        from gail_footstep.commands.parallel import ros_domain_base

        try:
            args.ros_domain_base = ros_domain_base(args.jobs)
        except ValueError as exc:
            raise SystemExit(f"evaluate: --jobs {args.jobs} --via ros: {exc}") from None
    if args.policy != "expert":  # a missing or unreadable policy file fails here, before any episode
        from gail_footstep.learning.policy import resolve_policy_path
        from gail_footstep.learning.runners.checkpoint import load_policy

        load_policy(resolve_policy_path(args.policy))
    records, distances = [], []
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
    runs = [(name, k) for name in names for k in range(args.episodes)]
    progress = tqdm(total=len(runs), desc="episodes" if args.episodes > 1 else "worlds",
                    unit="episode" if args.episodes > 1 else "world")
    from gail_footstep.commands.parallel import run_jobs

    if args.ray is not None:
        results = run_jobs(list(enumerate(runs)), _worker_init, (vars(args),), _ray_worker_episode, args.jobs,
                           args.ray)
    else:
        results = run_jobs(runs, _worker_init, (vars(args),), _worker_episode, args.jobs)
    try:
        for label, rec, dist in results:
            records.append(rec)
            distances.extend(dist)
            progress.update(1)
            tqdm.write(
                f"[evaluate] {label}: traversed={rec['traversed']} fell={rec['fell']} stalled={rec['stalled']} "
                f"touchdowns={rec['touchdowns']} min_edge={rec['min_edge_distance_m']} sim={rec['sim_time_s']} s"
            )
    finally:
        progress.close()
        results.close()
    summary = summarize(records, distances)
    if args.episodes > 1:
        summary = {
            **summary,
            "worlds": len(names),
            "episodes": len(records),
            "traversed_per_world": {n: sum(bool(r["traversed"]) for r in records if r["name"] == n) for n in names},
        }
    summary = {**summary, **summarize_safety(records)}
    out = {"suite": suite.name, "policy": args.policy, "via": args.via,
           "safety": args.safety if args.policy != "expert" else "-", "worlds": records, "summary": summary}
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    tmp = f"{args.json}.tmp{os.getpid()}"  # atomic: a reader never sees half a file
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
    os.replace(tmp, args.json)
    print(json.dumps(out["summary"], indent=2))
    return 0
