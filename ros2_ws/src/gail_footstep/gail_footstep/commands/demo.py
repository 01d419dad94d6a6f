"""`gail-footstep demo`: the main job (grows with the project; see README)."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="outputs/demo", help="output directory")


def run(args: argparse.Namespace) -> int:
    from gail_footstep.demo import run_demo

    return run_demo(args)
