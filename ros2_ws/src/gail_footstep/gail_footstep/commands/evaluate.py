"""`gail-footstep evaluate`: run a policy on every world of a suite and write the metrics JSON.

    gail-footstep evaluate --suite worlds/test.yaml --policy expert --json OUT [--plots DIR]
                           [--via inproc|ros] [--worlds NAME ...] [--max-sim-time S]

--via inproc (the default here, for speed) runs the cores in this process
(gail_footstep.evaluation.inproc); --via ros is meant to start sim_node, elevation_mapping_node,
swing_controller_node and expert_planner_node as processes on sim time (not finished yet, see
README). JSON: {"suite", "policy", "via", "worlds": [per-world records], "summary": {...}} with the
keys and definitions of gail_footstep.evaluation.metrics.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, help="suite YAML file")
    parser.add_argument("--policy", default="expert", choices=["expert"], help="footstep policy")
    parser.add_argument("--json", required=True, metavar="OUT", help="write the metrics JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write a side-profile PNG per world here")
    parser.add_argument("--via", default="inproc", choices=["inproc", "ros"], help="in one process or through the ROS graph")
    parser.add_argument("--worlds", nargs="+", metavar="NAME", help="only these worlds")
    parser.add_argument("--max-sim-time", type=float, default=600.0, help="sim-time limit per world [s]")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc
    from gail_footstep.evaluation.metrics import summarize
    from sim_bridge.worlds.spec import load_suite

    suite = load_suite(args.suite)
    names = list(args.worlds) if args.worlds else list(suite.names)
    for n in names:
        suite.world(n)  # KeyError listing the names
    if args.via == "ros":
        print("[evaluate] --via ros is not implemented yet; use --via inproc", file=sys.stderr)
        return 2
    records, distances = [], []
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
    for name in tqdm(names, desc="worlds", unit="world"):
        world = suite.world(name)
        rec, mon = run_episode_inproc(world, EpisodeConfig(max_sim_time_s=args.max_sim_time))
        records.append(rec)
        distances.extend(t["edge_distance_m"] for t in mon.touchdowns)
        if args.plots:
            from gail_footstep.evaluation.plots import plot_side_profile

            status = "traversed" if rec["traversed"] else ("fell" if rec["fell"] else "not traversed")
            plot_side_profile(mon.geometry, mon.touchdowns, os.path.join(args.plots, f"{name}.png"), f"{name}: {status}")
        tqdm.write(f"[evaluate] {name}: traversed={rec['traversed']} fell={rec['fell']} stalled={rec['stalled']} "
                   f"touchdowns={rec['touchdowns']} min_edge={rec['min_edge_distance_m']} sim={rec['sim_time_s']} s")
    out = {"suite": suite.name, "policy": args.policy, "via": args.via, "worlds": records, "summary": summarize(records, distances)}
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump(out, f, indent=2)
    print(json.dumps(out["summary"], indent=2))
    return 0
