"""`gail-footstep bag repair DIR`: make a bag whose recorder was killed readable (bags/repair.py)."""

from __future__ import annotations

import argparse
import sys

from gail_footstep.bags.repair import BagRepairError, repair_bag


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    repair = sub.add_parser("repair", help="rebuild DIR from the complete records of a killed writer")
    repair.add_argument("dirs", nargs="+", metavar="DIR", help="rosbag2 bag directories")


def run(args: argparse.Namespace) -> int:
    rc = 0
    for d in args.dirs:
        try:
            report = repair_bag(d)
        except BagRepairError as exc:
            print(f"gail-footstep bag repair: error: {exc}", file=sys.stderr)
            rc = 1
            continue
        if not report.repaired:
            print(f"[bag] {report.path}: complete already (metadata.yaml present); nothing to do")
        else:
            print(
                f"[bag] {report.path}: repaired, {report.messages} messages kept {report.topics}; "
                f"{report.truncated_bytes} bytes of incomplete tail dropped; original kept as {report.backup}"
            )
    return rc
