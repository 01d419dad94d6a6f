"""`gail-footstep train --action joint` (issue 7): GAIL / BC on the joint-mode pairs.

The same Runner (logs, checkpoints, --resume, policy.pt + config.json) as footstep mode, with:
- demonstrations: --bags folders / .mcap files -> learning.storage.joint_demos (joint_pairs + base
  pose) -> RUN/joint_dataset.npz (the policy views, written once; --resume reuses it); or .npz
  files (a view npz or joint arrays with base_pose);
- the generator's env: learning.envs.joint_physics.JointPhysicsEnv over --worlds (physics, one
  decision per 100 ms);
- policy.pt says action = "joint" and carries the JointModeConfig (smoothing, anchor, stack) it
  is executed with; the open-loop figure is the held-out Delta q error [rad]
  (learning.runners.joint_runner.JointRunner).
"""

from __future__ import annotations

import argparse
import os
import sys

from gail_footstep.learning.joint_space import ANCHORS, STACKS  # numpy only


def add_joint_arguments(parser: argparse.ArgumentParser) -> None:
    """The --action joint options (idempotent: a parser that has them is left as it is)."""
    if "--joint-smoothing" in parser._option_string_actions:
        return
    parser.add_argument(
        "--joint-smoothing", type=float, default=0.0, help="--action joint: EMA weight of the previous Delta q"
    )
    parser.add_argument("--joint-anchor", choices=ANCHORS, default="measured",
                        help="--action joint: Delta q added to the measured q or to the previous target")
    parser.add_argument(
        "--joint-stack",
        choices=STACKS,
        default="q",
        help="--action joint: per stacked frame the 12 joints, or also contact flags and base roll/pitch",
    )


def _demo_files(paths: list[str], out_dir: str, view, stack: str) -> list[str]:
    from gail_footstep.data.dataset import expand_inputs
    from gail_footstep.learning.storage.joint_demos import concat_episodes, joint_demo_arrays, view_arrays

    import numpy as np

    npz = [p for p in paths if p.endswith(".npz")]
    bags = [p for p in paths if not p.endswith(".npz")]
    if bags:
        target = os.path.join(out_dir, "joint_dataset.npz")
        if not os.path.exists(target):
            parts = []
            for bag in expand_inputs(bags):
                parts.append(joint_demo_arrays(bag))
                print(f"train: {bag}: {len(parts[-1]['action'])} joint pairs", file=sys.stderr)
            tmp = target + ".tmp.npz"
            np.savez(tmp, **view_arrays(concat_episodes(parts), view, stack))
            os.replace(tmp, target)
        npz.append(target)
    return npz


def run_joint(args: argparse.Namespace) -> int:
    import torch

    from gail_footstep.learning.envs.joint_physics import JointEnvConfig, JointPhysicsEnv
    from gail_footstep.learning.joint_space import JointModeConfig
    from gail_footstep.learning.observation import ViewConfig
    from gail_footstep.learning.algorithms import BCConfig
    from gail_footstep.learning.runners import CheckpointError, TrainConfig
    from gail_footstep.learning.runners.joint_runner import JointRunner
    from gail_footstep.learning.storage.joint_demos import load_joint_demos

    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)
    view = ViewConfig()
    joint = JointModeConfig(smoothing=args.joint_smoothing, anchor=args.joint_anchor, stack=args.joint_stack)
    from gail_footstep.commands.train import merge_demos, train_config

    sets = [load_joint_demos(p, view, joint.stack) for p in _demo_files(args.bags, args.out, view, joint.stack)]
    demos = merge_demos(sets, args)
    # joint targets are not (x, z) pairs: BC's squared error in normalised units (BCConfig.loss)
    cfg = train_config(args, TrainConfig(algo=args.algo, seed=args.seed, num_steps=256, bc=BCConfig(loss="mse")))
    env = (
        JointPhysicsEnv(JointEnvConfig(suite_path=args.worlds, joint=joint, view=view)) if args.algo == "gail" else None
    )
    extra = {"view": view.to_dict(), "bags": list(args.bags), "worlds": args.worlds, "control": bool(args.control),
             "action": "joint", "joint_mode": joint.to_dict()}
    try:
        runner = JointRunner(cfg, demos, env, args.out, tensorboard=not args.no_tensorboard, extra_config=extra,
                             joint_mode=joint)
        metrics = runner.train(resume=args.resume)
    except CheckpointError as exc:
        print(f"train: {exc}", file=sys.stderr)
        return 2
    finally:
        if env is not None:
            env.close()
    print("train: " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in metrics.items()))
    print(f"train: wrote {os.path.join(args.out, 'policy.pt')}")
    return 0
