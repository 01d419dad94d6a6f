"""`gail-footstep train`: GAIL or BC from demonstrations (bags or a dataset .npz) into RUN/.

--bags accepts bag folders / .mcap files (turned into RUN/dataset.npz by `gail-footstep dataset`,
issue 5, which caches) or .npz files (a dataset, or a fast-env fixture with view_* arrays).
GAIL's generator rolls out in the fast env over --worlds. --control replaces the expert actions by
uniform random ones (the no-demonstration control of shared/reference/gail.md).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gail_footstep.commands.outdir import add_force_argument

    add_force_argument(parser)
    parser.add_argument("--bags", nargs="+", required=True, metavar="PATH",
                        help="bag dirs, .mcap files, dataset .npz files or `collect` folders")
    parser.add_argument("--algo", choices=("gail", "bc"), default="gail")
    parser.add_argument("--action", choices=("footstep", "joint"), default="footstep")
    parser.add_argument(
        "--out", required=True, metavar="RUN", help="run folder (config.json, checkpoint.pt, policy.pt, tb/)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true", help="continue from RUN/checkpoint.pt")
    parser.add_argument("--iterations", type=int, default=None, help="GAIL iterations (default: TrainConfig)")
    parser.add_argument("--num-steps", type=int, default=None, help="sets of steps per GAIL rollout")
    parser.add_argument("--bc-epochs", type=int, default=None, help="BC epochs (alone or as warm start)")
    parser.add_argument("--no-bc-warm-start", action="store_true", help="GAIL from a fresh generator")
    parser.add_argument("--bc-coef", type=float, default=None,
                        help="GAIL: weight of the BC regulariser in every PPO minibatch (default: GAILConfig's, 0)")
    parser.add_argument("--bc-loss", choices=("distance", "mse", "bins"), default=None,
                        help="BC's loss (warm start, --algo bc, GAIL's regulariser): the per-leg foothold distance "
                             "[cm] (footstep default) or the squared error in normalised units (joint default)")
    parser.add_argument("--init-log-std", type=float, default=None,
                        help="initial policy log std, normalised action units (default: TrainConfig's)")
    parser.add_argument("--actor", choices=("cnn", "per_leg", "per_leg_bins"), default="per_leg_bins",
                        help="footstep mode's actor network (learning/models): the CNN over the whole view, one "
                             "network shared by the legs over the terrain ahead of each foot (Gaussian), or that "
                             "network choosing each leg's x among 1 cm bins (categorical; BC loss 'bins')")
    parser.add_argument("--worlds", default="worlds/train.yaml", help="suite the fast env samples from")
    parser.add_argument("--safety", choices=("none", "verifier"), default="none",
                        help="GAIL rollouts through the safety layer's verifier (learning.safety; a refused set holds "
                             "the feet) or as the policy proposes them (none)")
    parser.add_argument("--control", action="store_true", help="no-demonstration control: random expert actions")
    parser.add_argument("--no-tensorboard", action="store_true")
    parser.add_argument("--stop-after", type=int, default=None, metavar="UNITS",
                        help="stop after this many units (BC epochs + GAIL iterations; with --resume, at a "
                             "checkpoint) and write RUN/policy.pt from there")
    from gail_footstep.commands.train_joint import add_joint_arguments  # issue 7: --joint-* options

    add_joint_arguments(parser)


def _dataset_npz(paths: list[str], out_dir: str) -> list[str]:
    """The .npz files for --bags: .npz paths as given, a `gail-footstep collect` folder (it has
    collect.json) as its episodes/*.npz, bags through `gail-footstep dataset` (into
    out_dir/dataset.npz)."""
    import glob

    npz = [p for p in paths if p.endswith(".npz")]
    for p in paths:
        if os.path.isfile(os.path.join(p, "collect.json")):
            npz.extend(sorted(glob.glob(os.path.join(p, "episodes", "*.npz"))))
    bags = [p for p in paths if not p.endswith(".npz") and not os.path.isfile(os.path.join(p, "collect.json"))]
    if bags:
        target = os.path.join(out_dir, "dataset.npz")
        cmd = [
            sys.executable,
            "-m",
            "gail_footstep.cli",
            "dataset",
            "--bags",
            *bags,
            "--out",
            target,
            "--action",
            "footstep",
        ]
        if subprocess.run(cmd).returncode != 0:
            raise SystemExit(f"train: `{' '.join(cmd[2:])}` failed")
        npz.append(target)
    return npz


def run(args: argparse.Namespace) -> int:
    from gail_footstep.commands.outdir import claim_for

    claim_for(args, "train")  # a new, empty or earlier run folder (--resume continues it)
    if args.action == "joint":  # issue 7: same Runner, joint-mode pairs and env
        from gail_footstep.commands.train_joint import run_joint

        return run_joint(args)
    import torch

    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.observation import ViewConfig
    from gail_footstep.learning.runners import CheckpointError, Runner, TrainConfig
    from gail_footstep.learning.storage import load_demos

    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)
    view = ViewConfig()
    demos = merge_demos([load_demos(p, view) for p in _dataset_npz(args.bags, args.out)], args)
    cfg = train_config(args, TrainConfig(algo=args.algo, seed=args.seed, actor=args.actor))
    env = (
        FastFootstepEnv(FastEnvConfig(suite_path=args.worlds, view=view, safety=args.safety))
        if args.algo == "gail"
        else None
    )
    extra = {"view": view.to_dict(), "bags": list(args.bags), "worlds": args.worlds, "control": bool(args.control),
             "action": args.action, "safety_in_rollouts": args.safety}
    try:
        runner = Runner(cfg, demos, env, args.out, tensorboard=not args.no_tensorboard, extra_config=extra)
        metrics = runner.train(resume=args.resume, stop_after=args.stop_after)
        if "stopped_at" in metrics:  # the policy as it stands at that unit
            metrics = {**metrics, "algo": args.algo, **runner.write_policy()}
    except CheckpointError as exc:
        print(f"train: {exc}", file=sys.stderr)
        return 2
    print("train: " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in metrics.items()))
    print(f"train: wrote {os.path.join(args.out, 'policy.pt')}")
    return 0


def merge_demos(sets, args):
    """One DemoSet from several files (their episodes kept distinct); with --control the actions
    are replaced by uniform noise over the demonstrated range (the no-demonstration control)."""
    import numpy as np
    import torch

    from gail_footstep.learning.storage import DemoSet

    offset, parts = 0, []
    for d in sets:
        parts.append(DemoSet(d.obs, d.actions, d.episode + offset))
        offset += int(d.episode.max()) + 1 if len(d) else 0
    demos = DemoSet({k: torch.cat([p.obs[k] for p in parts]) for k in parts[0].obs},
                    torch.cat([p.actions for p in parts]), np.concatenate([p.episode for p in parts]))
    if args.control:
        lo, hi = demos.actions.min(0).values, demos.actions.max(0).values
        g = torch.Generator().manual_seed(args.seed + 1)
        demos.actions = lo + (hi - lo) * torch.rand(demos.actions.shape, generator=g)
    return demos


def train_config(args, cfg):
    """`cfg` with the command line's overrides (--iterations, --num-steps, --bc-epochs,
    --bc-loss, --init-log-std, --no-bc-warm-start, --bc-coef)."""
    from dataclasses import replace

    if args.iterations is not None:
        cfg = replace(cfg, iterations=args.iterations)
    if args.num_steps is not None:
        cfg = replace(cfg, num_steps=args.num_steps)
    if args.bc_epochs is not None:
        cfg = replace(cfg, bc=replace(cfg.bc, epochs=args.bc_epochs))
    if getattr(args, "bc_loss", None) is not None:
        cfg = replace(cfg, bc=replace(cfg.bc, loss=args.bc_loss))
    elif cfg.actor == "per_leg_bins":  # the categorical actor learns by its cross-entropy
        cfg = replace(cfg, bc=replace(cfg.bc, loss="bins"))
    if getattr(args, "init_log_std", None) is not None:
        cfg = replace(cfg, init_log_std=args.init_log_std)
    if args.no_bc_warm_start:
        cfg = replace(cfg, bc_warm_start=False)
    if getattr(args, "bc_coef", None) is not None:
        cfg = replace(cfg, gail=replace(cfg.gail, bc_coef=args.bc_coef))
    return cfg
