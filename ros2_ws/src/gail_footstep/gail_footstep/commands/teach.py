"""`gail-footstep teach --out DIR [--suite S --world W] [--episodes N] [--host H --port P --token T]`.

A person demonstrates: the graph of launch/teach.launch.yaml (sim_node, the mapper, the swing
controller and teach_node in place of the planner) runs with demo_recorder, one rosbag2 bag per
episode under DIR/<world>/ep<e>_seed<seed>, the same topics, rates and format as `gail-footstep
record --via ros`. teach_node serves the teaching page; its URL is printed. On the page the person
picks each leg's next foothold (the safety verifier colours every candidate and refuses what it
would refuse for a learned policy), then Step sends the set. End episode keeps the bag; Reset world
ends the episode as abandoned; either way the next episode starts a fresh graph (the page
reconnects by itself) until --episodes are done or Ctrl-C.

DIR/manifest.json (rewritten after every episode) is record's, with "demonstrator": "human" at the
top and in every episode: `gail-footstep dataset --bags DIR EXPERT_DIR` reads both kinds, and its
pairs carry which demonstrator gave them (bag_demonstrator). "ok" = no fall and not abandoned: an
episode the person ends before the top of the staircase is still a demonstration of every set it
holds (the expert's episodes must traverse to be ok; a person teaches the part they choose).

The monitor's stall rule is off (a person takes their time) and sim_node paces at
--real-time-factor (default 1: the robot moves at the speed a person watches).
"""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from pathlib import Path

DEMONSTRATOR = "human"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="smoke", help="suite YAML file or shipped suite name (default smoke)")
    parser.add_argument("--world", default=None, help="world name in the suite (default: its first)")
    parser.add_argument("--out", required=True, help="output directory: new, or empty")
    parser.add_argument("--episodes", type=int, default=1, help="episodes to teach (default 1; Ctrl-C ends sooner)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (laser noise); +1 per episode")
    parser.add_argument("--host", default="127.0.0.1", help="address the page binds (off loopback a token is made)")
    parser.add_argument("--port", type=int, default=8780, help="the page's TCP port")
    parser.add_argument("--token", default=None, help="the page's shared secret (default: none on loopback, a "
                                                      "random one otherwise)")
    parser.add_argument("--map-rate", type=float, default=1.0,
                        help="elevation maps per second of sim time (as record)")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="sim_node's pacing (0 = as fast as possible)")
    parser.add_argument("--max-sim-time", type=float, default=3600.0, help="sim-time limit per episode [s]")
    from gail_footstep.commands.outdir import add_force_argument

    add_force_argument(parser)


def run(args: argparse.Namespace) -> int:
    from gail_footstep.commands.outdir import OutDirError, claim_for
    from gail_footstep.commands.record import bag_message_counts, first_clock_s, write_manifest
    from gail_footstep.evaluation.metrics import MonitorConfig
    from gail_footstep.nodes.demo_recorder import DEFAULT_TOPICS
    from gail_footstep.nodes.ros_runner import GraphFailure, NodeSpec, RosEpisodeConfig, demo_recorder, run_episode_ros
    from gail_footstep.nodes.demo_recorder import RecorderNodeConfig
    from gail_footstep.teach.web import WebConfig
    from sim_bridge import topics as T
    from sim_bridge.worlds.spec import load_suite, resolve_suite_path

    if args.episodes < 1:
        print("gail-footstep teach: error: --episodes must be >= 1", file=sys.stderr)
        return 2
    suite_path = str(resolve_suite_path(args.suite))
    suite = load_suite(suite_path)
    world = args.world or suite.names[0]
    suite.world(world)  # KeyError listing the names
    token = args.token if args.token is not None else ("" if WebConfig(args.host, args.port, "x").is_loopback
                                                       else secrets.token_urlsafe(16))
    web = WebConfig(args.host, args.port, token)  # ValueError: off loopback without a token
    manifest_path = Path(args.out) / "manifest.json"
    if manifest_path.exists():
        raise OutDirError(f"--out {args.out}: {manifest_path.name} exists (a finished recording); choose a new --out")
    out = claim_for(args, "teach")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))  # a graph of its own
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    topics = [t.lstrip("/") for t in (*DEFAULT_TOPICS, T.TEACH_EVENTS.name) if t != T.SCAN.name]
    manifest = {"suite": suite_path, "via": "ros", "map_rate_hz": args.map_rate, "demonstrator": DEMONSTRATOR,
                "episodes": []}
    url = web.page_url()
    print(f"[teach] {world}: open {url} (the page reconnects at every new episode); Ctrl-C ends", flush=True)
    try:
        for e in range(args.episodes):
            seed = args.seed + e
            rel = f"{world}/ep{e:03d}_seed{seed}"
            bag = out / rel
            bag.parent.mkdir(parents=True, exist_ok=True)
            logs = out / "logs" / rel
            logs.mkdir(parents=True, exist_ok=True)
            config = RosEpisodeConfig(
                real_time_factor=args.real_time_factor, max_sim_time_s=args.max_sim_time,
                wall_timeout_s=1e7, traversed_grace_s=1e7,
                sim_params={"seed": seed, "start_gate_topic": RecorderNodeConfig.ready_topic},
                mapper_params={"publish_rate_hz": args.map_rate}, log_dir=str(logs))
            planner = NodeSpec("gail_footstep", "teach_node", {"host": web.host, "port": web.port, "token": web.token},
                               node_name="teach_node")
            recorder = demo_recorder(str(bag.resolve()), suite=suite_path, world=world, seed=seed, topics=topics,
                                     demonstrator=DEMONSTRATOR)
            print(f"[teach] episode {e}: starting the graph ({rel})", flush=True)
            try:
                record, _mon = run_episode_ros(suite_path, world, config, planner=planner, extra_nodes=[recorder],
                                               monitor=MonitorConfig(stall_s=1e9), log=print)
            except GraphFailure as exc:
                record = {"world": world, "traversed": False, "fell": False, "stalled": False,
                          "error": str(exc)[:2000]}
            ok = bool(not record["fell"] and not record.get("abandoned") and "error" not in record)
            has_bag = (bag / "metadata.yaml").exists()
            manifest["episodes"].append({
                "world": world, "episode": e, "seed": seed, "bag": rel, "ok": ok, "demonstrator": DEMONSTRATOR,
                "outcome": record, "message_counts": bag_message_counts(bag) if has_bag else {},
                "bag_first_clock_s": first_clock_s(bag) if has_bag else None})
            write_manifest(manifest_path, manifest)
            how = "abandoned" if record.get("abandoned") else ("ok" if ok else "failed")
            print(f"[teach] episode {e}: {how}; traversed={record['traversed']} fell={record['fell']} "
                  f"sim={record.get('sim_time_s')} s; {bag}" + (f"; error: {record['error'][:300]}"
                                                                 if "error" in record else ""), flush=True)
    except KeyboardInterrupt:
        print("[teach] interrupted: the episodes so far are in the manifest", flush=True)
    print(f"[teach] {len(manifest['episodes'])} episodes, {sum(ep['ok'] for ep in manifest['episodes'])} ok; "
          f"{manifest_path}")
    return 0
