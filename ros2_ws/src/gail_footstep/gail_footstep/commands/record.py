"""`gail-footstep record --suite FILE --out DIR [--episodes N] [--seed S] [--worlds ...] [--via ros|inproc]`.

Runs the scripted expert on every world of the suite (N episodes each; episode e of world w gets
seed S + (index of w) * N + e, which drives the laser noise and so the maps), one rosbag2 bag per
episode under DIR/<world>/ep<e>_seed<seed>, and DIR/manifest.json (rewritten after every episode):
  {"suite", "via", "map_rate_hz", "demonstrator": "expert", "episodes": [{"world", "episode", "seed",
   "bag" (relative to DIR), "demonstrator": "expert" (`gail-footstep teach` writes "human"),
   "ok", "outcome" (the evaluation metrics record: traversed, fell, stalled, ascended, descended,
   touchdowns, sim_time_s, wall_time_s, ...), "message_counts" (read back from the bag), "bytes"}]}
"ok" = traversed without a fall: `gail-footstep dataset --bags DIR` uses only the ok episodes
unless --include-failed.

--via ros (the default) runs the ROS graph per episode (gail_footstep.nodes.ros_runner:
sim_node in lockstep with swing_controller_node at real_time_factor 0, elevation_mapping_node,
expert_planner_node) with demo_recorder as an extra node; sim_node gets `seed` (laser noise), the
recorder stores suite, world and seed in the bag, the mapper publishes at --map-rate. The bag
starts at the first physics step: the recorder subscribes the default topics at start (before
sim_node exists), announces on /recorder_ready once every one has a matched publisher, and sim_node
(start_gate_topic) does not step before that, nor before the controller's and the mapper's "ready"
(ros_runner.sim_start_gate). Besides the simulator's topics the bag holds
/footstep_plan and /gait_status.
The outcome comes from the runner's EpisodeMonitor (the same metrics as `evaluate`). A graph that
fails to come up or a node that dies marks the episode failed with outcome["error"]; a bag whose
recorder had to be killed is repaired (outcome["bag_repaired"]). outcome["bag_starts_at_first_step"]:
the bag's first /clock is sim_node's first (one clock period after t = 0), i.e. nothing published
before the recorder matched was missed (a warning is printed otherwise). Node logs: DIR/logs/<bag>/.

Bag size: /scan (40 Hz, 1081 noisy float32 ranges: zstd barely shrinks them) is not recorded
unless --scan: the datasets use the maps, and with /scan a bag is about 13.7 MB per sim minute
(a 3-up-3-down world's 217 s episode: 49.4 MB) against about 7.6 MB without (27.6 MB), which keeps
an up-and-down episode of 5 + 5 steps (about 230-300 s) under the issue's 50 MB. Maps at 1 Hz are
about 9.5 MB of the 27.6 (640 KB each raw, 15x smaller in zstd chunks).

--jobs N records N episodes at once, each in a process of its own (spawned; with --via ros each
worker's graphs run in a ROS domain of their own, ROS_DOMAIN_ID + k, as `evaluate --jobs`); the
manifest lists the episodes in the same order, with the same bags and records, as --jobs 1 (in
process the records are equal; through the graph up to its own spread, see `evaluate --jobs`).
--ray [ADDRESS] runs the episodes as Ray tasks instead (commands/parallel.py): on a local instance
of --jobs CPUs, or on the cluster at ADDRESS; each bag is written on the worker's machine and
comes back into --out, and the manifest is the same as with --jobs.

--via inproc is the fast alternative (about 2x quicker: 0.63 wall s per sim s against 1.0-1.3
through the graph on this loaded 2-core machine): the same cores in this process
(gail_footstep.bags.inproc_record), the same simulator topics, types, rates and manifest; it has no
/footstep_plan and /gait_status (no nodes publish them).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, help="suite YAML file")
    parser.add_argument(
        "--out", required=True, help="output directory: new, empty, or an earlier record output with no manifest yet"
    )
    parser.add_argument("--episodes", type=int, default=1, help="episodes per world")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--worlds", nargs="+", metavar="NAME", help="only these worlds")
    parser.add_argument(
        "--via",
        default="ros",
        choices=["ros", "inproc"],
        help="through the ROS graph (default) or in this process (faster)",
    )
    parser.add_argument("--map-rate", type=float, default=1.0, help="elevation maps per second of sim time")
    parser.add_argument("--scan", action="store_true", help="also record /scan (see the module docstring for the size)")
    parser.add_argument("--max-sim-time", type=float, default=400.0,
                        help="sim-time limit per episode [s]; the expert's up-and-down worlds take 250-300 s "
                             "(the shipped policies' bags were recorded at 240, which cut them)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="episodes recorded at once, one process each (--via ros: a ROS domain each)")
    from gail_footstep.commands.parallel import add_ray_argument

    add_ray_argument(parser)
    parser.add_argument("--random-start", action="store_true",
                        help="--via inproc: draw each episode's start from the suites' start ranges (episode seed)")
    from gail_footstep.commands.outdir import add_force_argument

    add_force_argument(parser)


# The start ranges of tools/make_suites.py: 0.6-1.0 m before the first step edge, |yaw| <= 0.2 rad,
# |y| <= 0.1 m. --random-start draws from them, so that several episodes of one world put the feet
# at different phases of the stride relative to the edges (more distinct states per world).
START_EDGE_DISTANCE_M = (0.6, 1.0)
START_MAX_YAW_RAD = 0.2
START_MAX_Y_M = 0.1


def random_start(world, seed: int):
    """`world` with its start drawn from the suites' start ranges by `seed` (numpy default_rng):
    x = first flat length - U(0.6, 1.0) m, y ~ U(-0.1, 0.1) m, yaw ~ U(-0.2, 0.2) rad."""
    from dataclasses import replace

    import numpy as np

    from sim_bridge.worlds.spec import StartPose

    rng = np.random.default_rng(seed)
    first_edge_x = float(world.segments[0].length)
    x = first_edge_x - rng.uniform(*START_EDGE_DISTANCE_M)
    y = rng.uniform(-START_MAX_Y_M, START_MAX_Y_M)
    yaw = rng.uniform(-START_MAX_YAW_RAD, START_MAX_YAW_RAD)
    return replace(world, start=StartPose(x=round(x, 3), y=round(y, 3), yaw=round(yaw, 3)))


def _bytes(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def write_manifest(path: Path, manifest: dict) -> None:
    """A recording's manifest.json, whole or not at all (a temporary file beside it, then
    os.replace): a reader, or a run cut short, never sees half of it."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=2))
    os.replace(tmp, path)


def bag_message_counts(bag: Path) -> dict[str, int]:
    """Messages per topic as the bag's metadata states them."""
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        return {t: int(info.msgcount) for t, info in r.topics.items()}


def first_clock_s(bag: Path, n: int = 50) -> float | None:
    """The earliest /clock stamp among the bag's first `n` /clock messages [s] (None: no /clock or no
    .mcap file); reads only the first chunk(s)."""
    from mcap.reader import make_reader

    from gail_footstep.bags.recorder import TYPESTORE

    files = sorted(bag.glob("*.mcap"))
    if not files:
        return None
    stamps = []
    with open(files[0], "rb") as f:
        for _schema, _channel, message in make_reader(f).iter_messages(topics=["/clock"]):
            c = TYPESTORE.deserialize_cdr(message.data, "rosgraph_msgs/msg/Clock").clock
            stamps.append(c.sec + 1e-9 * c.nanosec)
            if len(stamps) >= n:
                break
    return min(stamps) if stamps else None


def _inproc_runner(args: argparse.Namespace, suite):
    from gail_footstep.bags.inproc_record import RecordConfig, record_episode

    config = RecordConfig(map_rate_hz=args.map_rate, record_scan=args.scan, max_sim_time_s=args.max_sim_time)

    def run_one(name: str, episode: int, seed: int, bag: Path) -> dict:
        meta = {"suite": str(args.suite), "world": name, "episode": episode}
        world = random_start(suite.world(name), seed) if args.random_start else suite.world(name)
        if args.random_start:
            meta["start"] = {"x": world.start.x, "y": world.start.y, "yaw": world.start.yaw}
        record, _counts = record_episode(world, bag, seed, meta, config)
        if args.random_start:
            record["start"] = meta["start"]
        return record

    return run_one


def _ros_runner(args: argparse.Namespace, out: Path, log):
    from gail_footstep.bags.repair import repair_bag
    from gail_footstep.nodes.ros_runner import GraphFailure, RosEpisodeConfig, demo_recorder, run_episode_ros
    from gail_footstep.nodes.demo_recorder import DEFAULT_TOPICS, RecorderNodeConfig
    from sim_bridge import topics as T
    from sim_bridge.physics.simulator import SimConfig

    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))  # a graph of its own
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    topics = [t.lstrip("/") for t in DEFAULT_TOPICS if args.scan or t != T.SCAN.name]  # in the graph's namespace
    suite_path = os.path.abspath(args.suite) if os.path.exists(args.suite) else str(args.suite)
    first_clock = 1.0 / SimConfig.clock_rate_hz  # sim_node's first /clock: after one clock period

    def run_one(name: str, episode: int, seed: int, bag: Path) -> dict:
        logs = out / "logs" / bag.relative_to(out)
        logs.mkdir(parents=True, exist_ok=True)
        config = RosEpisodeConfig(
            max_sim_time_s=args.max_sim_time,
            sim_params={"seed": seed, "start_gate_topic": RecorderNodeConfig.ready_topic},
            mapper_params={"publish_rate_hz": args.map_rate},
            log_dir=str(logs),
        )
        recorder = demo_recorder(str(bag.resolve()), suite=str(args.suite), world=name, seed=seed, topics=topics)
        try:
            record, _mon = run_episode_ros(suite_path, name, config, extra_nodes=[recorder], log=log)
        except GraphFailure as exc:
            record = {"world": name, "traversed": False, "fell": False, "stalled": False, "error": str(exc)[:2000]}
        if bag.exists() and not (bag / "metadata.yaml").exists():  # the recorder was killed: repair
            repair_bag(bag)
            record["bag_repaired"] = True
        if bag.exists():
            # sim_node's first /clock is one clock period after t = 0: a bag that starts there holds
            # everything sim_node published (see demo_recorder: subscribed before sim_node started).
            t0 = first_clock_s(bag)
            record["bag_first_clock_s"] = t0
            record["bag_starts_at_first_step"] = t0 is not None and abs(t0 - first_clock) < 1e-6
            if not record["bag_starts_at_first_step"]:
                log(
                    f"[record] WARNING {bag}: the bag's first /clock is {t0} s, not {first_clock} s: early "
                    f"messages missed"
                )
        return record

    return run_one


_WORKER: dict = {}


def _worker_init(arg_dict: dict, out: str) -> None:
    """Build this process's episode runner (in the parent for --jobs 1, in each pool worker else)."""
    from tqdm import tqdm

    from sim_bridge.worlds.spec import load_suite

    args = argparse.Namespace(**arg_dict)
    if args.via == "ros" and args.jobs > 1:
        from gail_footstep.commands.parallel import pool_worker_domain

        os.environ["ROS_DOMAIN_ID"] = str(pool_worker_domain(args.ros_domain_base, args.jobs))
    suite = load_suite(args.suite)
    _WORKER["run"] = _inproc_runner(args, suite) if args.via == "inproc" else _ros_runner(args, Path(out), tqdm.write)


def _worker_episode(job: tuple[str, int, int, str, str]) -> dict:
    """(world, episode, seed, bag path, rel) -> the episode's manifest entry."""
    name, e, seed, bag, rel = job
    bag = Path(bag)
    record = _WORKER["run"](name, e, seed, bag)
    ok = bool(record["traversed"] and not record["fell"] and "error" not in record)
    counts = bag_message_counts(bag) if (bag / "metadata.yaml").exists() else {}
    size = _bytes(bag) if bag.exists() else 0
    return {"world": name, "episode": e, "seed": seed, "bag": rel, "ok": ok, "demonstrator": "expert",
            "outcome": record, "message_counts": counts, "bytes": size}


def _ray_episode(indexed_job: tuple[int, tuple]) -> tuple[dict, dict[str, bytes]]:
    """A Ray task's episode: the bag is written to a temporary folder on the worker's machine and
    comes back as {path inside the bag: bytes} with the manifest entry, for the caller to write
    under its --out (a cluster's nodes share no disk with it)."""
    import shutil
    import tempfile

    from gail_footstep.commands.parallel import ray_domain

    index, (name, e, seed, _bag, rel) = indexed_job
    os.environ["ROS_DOMAIN_ID"] = str(ray_domain(index))  # read when the episode's graph starts
    tmp = Path(tempfile.mkdtemp(prefix="gail_footstep_ray_"))
    try:
        bag = tmp / "bag"
        entry = _worker_episode((name, e, seed, str(bag), rel))
        files = {f.relative_to(bag).as_posix(): f.read_bytes() for f in bag.rglob("*") if f.is_file()}
        return entry, files
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sim_bridge.worlds.spec import load_suite, resolve_suite_path

    if args.episodes < 1 or args.jobs < 1:
        print("gail-footstep record: error: --episodes and --jobs must be >= 1", file=sys.stderr)
        return 2
    if args.random_start and args.via != "inproc":
        print("gail-footstep record: error: --random-start needs --via inproc (sim_node loads the suite's start)",
              file=sys.stderr)
        return 2
    args.suite = str(resolve_suite_path(args.suite))  # a path, or a shipped suite's name (smoke, test.yaml)
    suite = load_suite(args.suite)
    names = list(args.worlds) if args.worlds else list(suite.names)
    for n in names:
        suite.world(n)  # KeyError listing the names
    from gail_footstep.commands.outdir import OutDirError, claim_for

    manifest_path = Path(args.out) / "manifest.json"
    if manifest_path.exists():  # record appends no episodes to a finished recording and replaces no bag
        raise OutDirError(f"--out {args.out}: {manifest_path.name} exists (a finished recording); choose a new --out")
    if args.jobs > 1 and args.via == "ros":  # a domain per worker, from this process's own (or a free-looking one)
        from gail_footstep.commands.parallel import ros_domain_base

        try:
            args.ros_domain_base = ros_domain_base(args.jobs)
        except ValueError as exc:
            print(f"gail-footstep record: error: --jobs {args.jobs} --via ros: {exc}", file=sys.stderr)
            return 2
    out = claim_for(args, "record")
    manifest = {"suite": str(args.suite), "via": args.via, "map_rate_hz": args.map_rate, "demonstrator": "expert",
                "episodes": []}
    jobs = []
    for wi, name in enumerate(names):
        for e in range(args.episodes):
            seed = args.seed + wi * args.episodes + e
            rel = f"{name}/ep{e:03d}_seed{seed}"
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            jobs.append((name, e, seed, str(out / rel), rel))
    from gail_footstep.commands.parallel import run_jobs

    arg_dict = {k: v for k, v in vars(args).items() if k != "func"}
    if args.ray is not None:  # Ray: the bags come back as bytes (_ray_episode)
        arg_dict["jobs"] = 1  # domains come from ray_domain, not from pool workers
        inner = run_jobs(list(enumerate(jobs)), _worker_init, (arg_dict, str(out)), _ray_episode, args.jobs, args.ray)
        results = inner
    else:
        inner = run_jobs(jobs, _worker_init, (arg_dict, str(out)), _worker_episode, args.jobs)
        results = ((entry, None) for entry in inner)
    try:
        for entry, files in tqdm(results, total=len(jobs), desc="episodes", unit="ep"):
            if files is not None:
                for rel, data in files.items():
                    path = out / entry["bag"] / rel
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.write_bytes(data)
            manifest["episodes"].append(entry)
            record, size = entry["outcome"], entry["bytes"]
            tqdm.write(f"[record] {entry['bag']}: {'ok' if entry['ok'] else 'FAILED'} traversed={record['traversed']} "
                       f"fell={record['fell']} stalled={record['stalled']} sim={record.get('sim_time_s')} s, "
                       f"wall={record.get('wall_time_s')} s, {size / 1e6:.1f} MB"
                       + (f"; error: {record['error'][:300]}" if "error" in record else ""))
            write_manifest(manifest_path, manifest)  # the manifest is complete after every episode
    finally:
        inner.close()
    n_ok = sum(ep["ok"] for ep in manifest["episodes"])
    print(
        f"[record] {len(jobs)} episodes, {n_ok} ok, {len(jobs) - n_ok} failed (left out of datasets); {manifest_path}"
    )
    return 0
