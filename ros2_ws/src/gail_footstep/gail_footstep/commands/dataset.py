"""`gail-footstep dataset --bags PATH... --out FILE.npz [--action footstep|joint]`: bags -> training pairs.

PATHs are rosbag2 directories (mcap or sqlite3), bare .mcap files, or a `gail-footstep record`
output directory (its manifest's successful episodes; --include-failed adds the failed ones).
The arrays and the rules: gail_footstep.data.dataset / gail_footstep.data.extract.
"""

from __future__ import annotations

import argparse
import sys

from gail_footstep.data.bagread import BagError
from gail_footstep.data.dataset import MODES, build_dataset, default_cache_dir, write_dataset


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--bags", nargs="+", required=True, metavar="PATH", help="bag directories, .mcap files or record output dirs"
    )
    parser.add_argument("--out", required=True, metavar="FILE.npz", help="output file (written atomically)")
    parser.add_argument(
        "--action", choices=MODES, default="footstep", help="footstep (8-D per set of steps) or joint (12-D per 100 ms)"
    )
    parser.add_argument("--cache-dir", default=None, help=f"per-bag cache (default {default_cache_dir()})")
    parser.add_argument("--no-cache", action="store_true", help="always read the bags")
    parser.add_argument("--include-failed", action="store_true", help="also use episodes the manifest marks as failed")


def run(args: argparse.Namespace) -> int:
    cache = None if args.no_cache else (args.cache_dir or "default")
    try:
        arrays, summary = build_dataset(args.bags, args.action, cache_dir=cache, include_failed=args.include_failed)
        path = write_dataset(args.out, arrays)
    except (BagError, ValueError) as exc:
        print(f"gail-footstep dataset: error: {exc}", file=sys.stderr)
        return 2
    print(f"[dataset] {args.action}: {summary.line(args.action)}")
    shapes = ", ".join(f"{k} {tuple(v.shape)}" for k, v in arrays.items())
    print(f"[dataset] wrote {path}: {shapes}")
    return 0
