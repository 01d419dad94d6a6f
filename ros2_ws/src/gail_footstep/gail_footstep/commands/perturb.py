"""`gail-footstep perturb --bags DIR [DIR ...] --out OUT [--noise-min M --noise-max M --keep-prob P --seed S]`.

Demonstrations with a person's noise (gail_footstep.learning.demo_noise): every episode of the `collect`
folders given is copied to OUT/episodes/ with its labels perturbed (each stepping leg kept with
probability P, else its foothold moved 2-4 cm forward or back), the expert's own labels kept beside
them as clean_action. OUT/collect.json lists the sources, the noise and the counts, so that
`gail-footstep train --bags OUT` reads OUT like any collect folder. Episode i (in input order)
draws from numpy's default_rng([S, i]): the same seed gives the same labels. OUT must be new or
empty; nothing else is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bags", nargs="+", required=True, metavar="DIR", help="`gail-footstep collect` folders")
    parser.add_argument("--out", required=True, metavar="OUT", help="new or empty output folder")
    parser.add_argument("--noise-min", type=float, default=0.02, help="least foothold offset in x [m]")
    parser.add_argument("--noise-max", type=float, default=0.04, help="largest foothold offset in x [m]")
    parser.add_argument("--keep-prob", type=float, default=0.15, help="probability that a stepping leg is kept")
    parser.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from gail_footstep.learning.demo_noise import NoiseConfig, perturb_actions

    config = NoiseConfig(args.noise_min, args.noise_max, args.keep_prob)  # ValueError: the CLI's one line
    files = []
    for d in map(Path, args.bags):
        if not (d / "collect.json").is_file():
            print(f"gail-footstep perturb: error: {d}: not a `gail-footstep collect` folder (no collect.json)",
                  file=sys.stderr)
            return 2
        files += sorted((d / "episodes").glob("*.npz"))
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        print(f"gail-footstep perturb: error: --out {out}: not empty; choose a new folder", file=sys.stderr)
        return 2
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    totals = {"legs_stepping": 0, "kept": 0, "moved": 0}
    episodes = {}
    for i, f in enumerate(tqdm(files, desc="perturb", unit="ep")):
        with np.load(f, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["clean_action"] = arrays["action"]
        arrays["action"], counts = perturb_actions(arrays["action"], np.random.default_rng([args.seed, i]), config)
        name = f.name if f.name not in episodes else f"{f.parent.parent.name}_{f.name}"
        np.savez_compressed(out / "episodes" / name, **arrays)
        episodes[name] = {"source": str(f), **counts}
        for k in totals:
            totals[k] += counts[k]
    doc = {"runs": [], "perturbed": {"sources": [str(d) for d in args.bags], "noise_min_m": config.noise_min_m,
                                     "noise_max_m": config.noise_max_m, "keep_prob": config.keep_prob,
                                     "seed": args.seed, **totals}, "episodes": episodes}
    (out / "collect.json").write_text(json.dumps(doc, indent=1))
    print(f"[perturb] {len(files)} episodes, {totals['legs_stepping']} stepping legs: {totals['moved']} moved "
          f"{config.noise_min_m:g}-{config.noise_max_m:g} m, {totals['kept']} kept; {out}")
    return 0
