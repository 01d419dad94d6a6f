"""`gail-footstep collect`: expert-labelled physics states in bulk (demonstrations, DART, DAgger).

    gail-footstep collect --suite worlds/train.yaml --out DIR [--episodes K] [--seed S] [--random-start]
                          [--noise-x M] [--keep-prob P] [--policy PATH --beta B] [--jobs N]

Runs K episodes per world of the suite in in-process physics (learning.utils.physics_collect) and
writes one DIR/episodes/<world>_s<seed>.npz per episode (the dataset format: `train --bags DIR`
reads them all) and DIR/collect.json (the arguments and each episode's figures). An episode whose
file exists is skipped, so a stopped run resumes where it was. DIR must be new, empty, or an
earlier `collect` output (it has collect.json): nothing else is overwritten.

--policy with --beta < 1 makes it DAgger: the learner (the policy with no safety layer) executes
a set with probability 1 - beta, and every state is labelled with the expert's plan.
--ray [ADDRESS] runs the episodes as Ray tasks (commands/parallel.py): on a local instance of
--jobs CPUs, or on a running cluster; each episode's file is written on the worker's machine and
comes back into DIR (the policy file of --policy must be at the same path on every node).
Episode k of world i has the seed S * 1000 + 10 i + k; with --random-start its start is drawn
from the suites' start ranges with that seed (`record --random-start`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

MARKER = "collect.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="worlds/train.yaml", help="suite YAML file (a path or a shipped name)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (episodes/, collect.json)")
    parser.add_argument("--episodes", type=int, default=1, help="episodes per world")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the episodes")
    parser.add_argument("--worlds", nargs="+", metavar="NAME", help="only these worlds")
    parser.add_argument("--random-start", action="store_true", help="draw each start from the suites' start ranges")
    parser.add_argument("--noise-x", type=float, default=0.0, help="DART: std of a stepping leg's x perturbation [m]")
    parser.add_argument("--keep-prob", type=float, default=0.0, help="DART: probability that a stepping leg is kept")
    parser.add_argument("--policy", help="DAgger: the learner (a footstep policy file), run with no safety layer")
    parser.add_argument("--beta", type=float, default=1.0, help="probability that the expert executes a set")
    parser.add_argument("--max-sim-time", type=float, default=600.0, help="sim-time limit per episode [s]")
    parser.add_argument("--jobs", type=int, default=1, help="episodes run at once, one process each")
    from gail_footstep.commands.parallel import add_ray_argument

    add_ray_argument(parser)


_WORKER: dict = {}


def _init(arg_dict: dict) -> None:
    import torch

    from gail_footstep.learning.utils.physics_collect import CollectConfig

    torch.set_num_threads(1)
    args = argparse.Namespace(**arg_dict)
    learner = None
    if args.policy:
        from gail_footstep.learning.policy import FootstepPolicy, resolve_policy_path

        policy = FootstepPolicy.from_file(resolve_policy_path(args.policy), safety="none")
        learner = policy.act
    _WORKER.update(args=args, learner=learner,
                   config=CollectConfig(beta=args.beta, noise_x_m=args.noise_x, keep_prob=args.keep_prob,
                                        max_sim_time_s=args.max_sim_time))


def _episode(job: tuple) -> dict:
    import numpy as np

    from gail_footstep.commands.record import random_start
    from gail_footstep.learning.utils.physics_collect import collect_episode
    from sim_bridge.worlds.spec import load_suite

    path, world_name, seed = job
    args = _WORKER["args"]
    world = load_suite(args.suite).world(world_name)
    if args.random_start:
        world = random_start(world, seed)
    t0 = time.perf_counter()
    arrays, stats = collect_episode(world, seed, _WORKER["config"], _WORKER["learner"])
    arrays["world"] = np.array([world_name] * len(arrays["action"]))
    tmp = path + ".tmp.npz"
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    return {**stats, "file": os.path.basename(path), "start": [world.start.x, world.start.y, world.start.yaw],
            "wall_time_s": round(time.perf_counter() - t0, 1)}


def _ray_episode(job: tuple) -> tuple[dict, bytes]:
    """A Ray task's episode: its .npz is written on the worker's machine and comes back as bytes."""
    import shutil
    import tempfile

    path, world_name, seed = job
    tmp = tempfile.mkdtemp(prefix="gail_footstep_ray_")
    try:
        local = os.path.join(tmp, os.path.basename(path))
        stats = _episode((local, world_name, seed))
        with open(local, "rb") as f:
            return stats, f.read()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sim_bridge.worlds.spec import WorldSpecError, load_suite, resolve_suite_path

    try:
        args.suite = str(resolve_suite_path(args.suite))
        suite = load_suite(args.suite)
    except (FileNotFoundError, WorldSpecError) as exc:
        print(f"collect: --suite: {exc}", file=sys.stderr)
        return 2
    if args.episodes < 1 or args.jobs < 1:
        print("collect: --episodes and --jobs must be >= 1", file=sys.stderr)
        return 2
    if args.beta < 1.0 and not args.policy:
        print("collect: --beta < 1 needs --policy (the learner that executes the other sets)", file=sys.stderr)
        return 2
    names = list(args.worlds) if args.worlds else list(suite.names)
    for n in names:
        if n not in suite.names:
            print(f"collect: --worlds: {n!r} is not a world of {args.suite}", file=sys.stderr)
            return 2
    marker = os.path.join(args.out, MARKER)
    if os.path.isdir(args.out) and os.listdir(args.out) and not os.path.isfile(marker):
        print(f"collect: --out {args.out}: not empty and not a collect output (no {MARKER}); refusing to write there",
              file=sys.stderr)
        return 2
    ep_dir = os.path.join(args.out, "episodes")
    os.makedirs(ep_dir, exist_ok=True)
    log = json.load(open(marker)) if os.path.isfile(marker) else {"runs": [], "episodes": {}}
    log["runs"].append({k: v for k, v in vars(args).items()})
    jobs = []
    for i, name in enumerate(suite.names):
        if name not in names:
            continue
        for k in range(args.episodes):
            seed = args.seed * 1000 + 10 * i + k
            path = os.path.join(ep_dir, f"{name}_s{seed}.npz")
            if not os.path.isfile(path):
                jobs.append((path, name, seed))
    print(
        f"[collect] {len(jobs)} episodes to run into {ep_dir} ({len(names) * args.episodes - len(jobs)} there already)",
        flush=True,
    )

    def save() -> None:
        tmp = marker + ".tmp"
        with open(tmp, "w") as f:
            json.dump(log, f, indent=1)
        os.replace(tmp, marker)

    save()
    progress = tqdm(total=len(jobs), desc="collect", unit="episode")
    from gail_footstep.commands.parallel import run_jobs

    arg_dict = {k: v for k, v in vars(args).items()}
    if args.ray is not None:
        inner = run_jobs(jobs, _init, (arg_dict,), _ray_episode, args.jobs, args.ray)
    else:
        inner = run_jobs(jobs, _init, (arg_dict,), _episode, args.jobs)
    pairs = 0
    try:
        for result in inner:
            st = result
            if args.ray is not None:
                st, data = result
                path = os.path.join(ep_dir, st["file"])
                with open(path + ".tmp.npz", "wb") as f:
                    f.write(data)
                os.replace(path + ".tmp.npz", path)
            log["episodes"][st["file"]] = st
            pairs += st["sets"]
            save()
            progress.update(1)
            tqdm.write(f"[collect] {st['file']}: sets={st['sets']} learner={st['by_learner']} "
                       f"perturbed={st['perturbed']} traversed={st['traversed']} fell={st['fell']} "
                       f"sim={st['sim_time_s']:.0f} s wall={st['wall_time_s']} s")
    finally:
        progress.close()
        inner.close()
    print(
        f"[collect] {pairs} labelled states in {len(jobs)} episodes; "
        f"{sum(e['sets'] for e in log['episodes'].values())} "
        f"in {len(log['episodes'])} episodes in {args.out}"
    )
    return 0
