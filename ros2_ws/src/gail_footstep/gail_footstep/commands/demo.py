"""`gail-footstep demo`: the main job; see commands/demo_job.py for what it writes."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gail_footstep.commands.outdir import add_force_argument

    parser.add_argument(
        "--out",
        default="outputs/demo",
        help="output folder: new, empty, or an earlier demo's (whose files it replaces)",
    )
    add_force_argument(parser)
    parser.add_argument("--suite", default="test.yaml", help="suite file or installed name")
    parser.add_argument("--world", help="world name (default: the suite's first up-landing-down world)")
    parser.add_argument(
        "--policy",
        default="gail",
        help="the shipped policy (gail, bc, gail-joint, bc-joint), 'expert' or a policy file",
    )
    parser.add_argument(
        "--safety",
        choices=("none", "verifier"),
        default="none",
        help="the learned policy's safety layer: none (the policy plans alone) or the veto-only verifier",
    )
    parser.add_argument("--max-sim-time", type=float, default=400.0, help="sim-time limit of the episode [s]")
    parser.add_argument("--frame-period", type=float, default=1.0, help="sim seconds between video frames [s]")


def run(args: argparse.Namespace) -> int:
    from gail_footstep.commands.demo_job import run_demo

    return run_demo(args)
