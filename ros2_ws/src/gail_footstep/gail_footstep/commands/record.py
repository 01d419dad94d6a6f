"""`gail-footstep record --suite FILE --out DIR [--episodes N] [--seed S] [--worlds ...]`: demonstrations.

Runs the scripted expert on every world of the suite (N episodes each; episode e of world w gets
seed S + (index of w) * N + e, which drives the laser noise and so the maps), one rosbag2 bag per
episode under DIR/<world>/ep<e>, and DIR/manifest.json:
  {"suite", "episodes": [{"world", "episode", "seed", "bag" (relative to DIR), "ok", "outcome"
   (the evaluation metrics record: traversed, fell, stalled, ascended, descended, touchdowns, ...),
   "message_counts", "bytes"}]}
"ok" = traversed without a fall: `gail-footstep dataset --bags DIR` uses only the ok episodes
unless --include-failed. --via inproc (the only path so far) records from the cores in this process
(gail_footstep.bags.inproc_record); the ROS-graph path waits for swing_controller_node and
expert_planner_node.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, help="suite YAML file")
    parser.add_argument("--out", required=True, help="output directory (must not hold a manifest yet)")
    parser.add_argument("--episodes", type=int, default=1, help="episodes per world")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--worlds", nargs="+", metavar="NAME", help="only these worlds")
    parser.add_argument("--via", default="inproc", choices=["inproc"], help="how the episodes run")
    parser.add_argument("--map-rate", type=float, default=1.0, help="elevation maps per second of sim time")
    parser.add_argument("--no-scan", action="store_true", help="do not record /scan")
    parser.add_argument("--max-sim-time", type=float, default=240.0, help="sim-time limit per episode [s]")


def _bytes(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from gail_footstep.bags.inproc_record import RecordConfig, record_episode
    from sim_bridge.worlds.spec import load_suite

    if args.episodes < 1:
        print("gail-footstep record: error: --episodes must be >= 1", file=sys.stderr)
        return 2
    suite = load_suite(args.suite)
    names = list(args.worlds) if args.worlds else list(suite.names)
    for n in names:
        suite.world(n)  # KeyError listing the names
    out = Path(args.out)
    manifest_path = out / "manifest.json"
    if manifest_path.exists():
        print(f"gail-footstep record: error: {manifest_path} exists; choose a new --out", file=sys.stderr)
        return 2
    config = RecordConfig(map_rate_hz=args.map_rate, record_scan=not args.no_scan, max_sim_time_s=args.max_sim_time)
    manifest = {"suite": str(args.suite), "via": args.via, "map_rate_hz": args.map_rate, "episodes": []}
    jobs = [(wi, name, e) for wi, name in enumerate(names) for e in range(args.episodes)]
    for wi, name, e in tqdm(jobs, desc="episodes", unit="ep"):
        seed = args.seed + wi * args.episodes + e
        rel = f"{name}/ep{e:03d}_seed{seed}"
        bag = out / rel
        bag.parent.mkdir(parents=True, exist_ok=True)
        record, counts = record_episode(suite.world(name), bag, seed, {"suite": str(args.suite), "world": name, "episode": e}, config)
        ok = bool(record["traversed"] and not record["fell"])
        manifest["episodes"].append({"world": name, "episode": e, "seed": seed, "bag": rel, "ok": ok,
                                     "outcome": record, "message_counts": counts, "bytes": _bytes(bag)})
        tqdm.write(f"[record] {rel}: {'ok' if ok else 'FAILED'} traversed={record['traversed']} fell={record['fell']} "
                   f"stalled={record['stalled']} sim={record['sim_time_s']} s, {_bytes(bag) / 1e6:.1f} MB")
        tmp = manifest_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(manifest, indent=2))
        os.replace(tmp, manifest_path)  # the manifest is complete after every episode
    n_ok = sum(ep["ok"] for ep in manifest["episodes"])
    print(f"[record] {len(jobs)} episodes, {n_ok} ok, {len(jobs) - n_ok} failed (left out of datasets); {manifest_path}")
    return 0
