"""`gail-footstep learning-curve`: closed-loop success against the number of demonstration pairs.

    gail-footstep learning-curve --bags COLLECT_DIR... --out DIR [--sizes 500 2000 5000 ...]
                                 [--suite worlds/val.yaml] [--algo bc] [--episodes 1] [--jobs 2] [--via inproc|fast]
                                 [--train-args "..."] [--figure docs/learning_curve.png]

The report's open question ("a significantly bigger training set is necessary") as a number. For
each size N, whole demonstration episodes are drawn (a seeded permutation of the episode files of
the `collect` folders, taken in order until they hold >= N pairs), a policy is trained on them
(`gail-footstep train --algo ALGO`, the same command as the shipped policies, --train-args added),
and evaluated on --suite with no safety layer (`evaluate --safety none`): in physics (--via inproc,
the default) or in the fast kinematic env (--via fast: ~50x cheaper, the same worlds and decoding,
no dynamics; a set that fails its feasibility checks ends the episode, so its rates are not those
of physics and serve only to compare sizes with each other). Larger sizes
hold every episode of the smaller ones. Writes DIR/size_<N>/ (the run, its evaluation and logs),
DIR/curve.json ({size: pairs, traversed rate, fall rate, stall rate}) and DIR/curve.png (or
--figure). A size whose run and evaluation exist is not run again.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shlex
import subprocess
import sys
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bags", nargs="+", required=True, metavar="COLLECT_DIR",
                        help="`gail-footstep collect` folders (their episodes/*.npz)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--sizes", nargs="+", type=int, default=[500, 2000, 5000, 10000], help="pairs per point")
    parser.add_argument("--suite", default="worlds/val.yaml", help="the closed-loop suite (never trained on)")
    parser.add_argument("--algo", choices=("bc", "gail"), default="bc")
    parser.add_argument("--episodes", type=int, default=1, help="evaluation episodes per world")
    parser.add_argument("--jobs", type=int, default=2, help="evaluation episodes at once")
    parser.add_argument("--via", choices=("inproc", "fast"), default="inproc",
                        help="evaluate in physics (inproc) or in the fast kinematic env")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode draw and of training")
    parser.add_argument("--train-args", default="--bc-epochs 100", help="further `train` arguments (one string)")
    parser.add_argument("--figure", help="write the plot here too")


def episode_files(dirs: list[str]) -> list[str]:
    """The episode .npz files of the collect folders, sorted."""
    out = []
    for d in dirs:
        if not os.path.isfile(os.path.join(d, "collect.json")):
            raise SystemExit(f"learning-curve: --bags {d}: not a `gail-footstep collect` folder (no collect.json)")
        out.extend(sorted(glob.glob(os.path.join(d, "episodes", "*.npz"))))
    return out


def draw(files: list[str], pairs: list[int], sizes: list[int], seed: int) -> dict[int, list[str]]:
    """size -> the first files of one seeded permutation holding >= size pairs (nested subsets)."""
    import numpy as np

    order = np.random.default_rng(seed).permutation(len(files))
    out = {}
    for n in sorted(sizes):
        total, chosen = 0, []
        for i in order:
            if total >= n:
                break
            chosen.append(files[i])
            total += pairs[i]
        out[n] = chosen
    return out


def plot(curve: list[dict], path: str, suite: str, algo: str, via: str = "inproc") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [c["pairs"] for c in curve]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(x, [c["traversed_rate"] for c in curve], "o-", label="traversed")
    ax.plot(x, [c["fall_rate"] for c in curve], "s--", label="fell")
    ax.axhline(4 / 7, color="0.5", ls=":", lw=1, label="report: 4/7 (no safety layer)")
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("demonstration pairs (sets of steps)")
    ax.set_ylabel("fraction of episodes")
    where = "physics" if via == "inproc" else "fast env"
    ax.set_title(f"{algo.upper()}, no safety layer, {where}, {suite}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    files = episode_files(args.bags)
    if not files:
        print("learning-curve: --bags hold no episodes", file=sys.stderr)
        return 2
    pairs = []
    for f in files:
        with np.load(f) as z:
            pairs.append(int(z["action"].shape[0]))
    total = sum(pairs)
    if max(args.sizes) > total:
        print(f"learning-curve: --sizes {max(args.sizes)} > the {total} pairs in --bags", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    subsets = draw(files, pairs, args.sizes, args.seed)
    curve = []
    for n, chosen in subsets.items():
        d = os.path.join(args.out, f"size_{n}")
        os.makedirs(d, exist_ok=True)
        t0 = time.perf_counter()
        policy, ev = os.path.join(d, "run", "policy.pt"), os.path.join(d, "evaluation.json")
        if not os.path.isfile(policy):
            cmd = [sys.executable, "-m", "gail_footstep.cli", "train", "--bags", *chosen, "--algo", args.algo,
                   "--out", os.path.join(d, "run"), "--seed", str(args.seed), "--no-tensorboard",
                   *shlex.split(args.train_args)]
            with open(os.path.join(d, "train.log"), "w") as log:
                if subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode != 0:
                    raise SystemExit(f"learning-curve: training failed; see {os.path.join(d, 'train.log')}")
        if not os.path.isfile(ev):
            cmd = [sys.executable, "-m", "gail_footstep.cli", "evaluate", "--suite", args.suite, "--policy", policy,
                   "--safety", "none", "--via", args.via, "--json", ev,
                   "--episodes", str(args.episodes), "--jobs", str(args.jobs)]
            with open(os.path.join(d, "evaluate.log"), "w") as log:
                if subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode != 0:
                    raise SystemExit(f"learning-curve: evaluation failed; see {os.path.join(d, 'evaluate.log')}")
        s = json.load(open(ev))["summary"]
        recs = json.load(open(ev))["worlds"]
        point = {"size": n, "pairs": sum(pairs[files.index(f)] for f in chosen), "episodes_trained": len(chosen),
                 "traversed_rate": s["traversed_rate"], "fall_rate": s["fall_rate"],
                 "stall_rate": float(np.mean([bool(r.get("stalled")) for r in recs])), "evaluated": len(recs)}
        curve.append(point)
        print(f"[learning-curve] {point} ({time.perf_counter() - t0:.0f} s)", flush=True)
    out = {"suite": args.suite, "via": args.via, "algo": args.algo, "train_args": args.train_args, "seed": args.seed,
           "curve": curve}
    with open(os.path.join(args.out, "curve.json"), "w") as f:
        json.dump(out, f, indent=2)
    plot(curve, os.path.join(args.out, "curve.png"), args.suite, args.algo, args.via)
    if args.figure:
        plot(curve, args.figure, args.suite, args.algo, args.via)
    print(f"[learning-curve] wrote {os.path.join(args.out, 'curve.json')}")
    return 0
