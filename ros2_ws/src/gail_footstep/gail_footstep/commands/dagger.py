"""`gail-footstep dagger`: aggregate expert labels on the states a learned policy visits (DAgger).

    gail-footstep dagger --bags BAGS... --out RUN [--rounds 3] [--episodes 36] [--worlds worlds/train.yaml]

The fast-env counterpart of DAgger in physics (`gail-footstep collect --policy ... --beta`).
Behaviour cloning on the bags' pairs alone sees only the states the expert visits; a learner that
is a few centimetres off drifts into stances the expert never showed (feet at edges, a hind foot
left a tread behind) and there its errors compound (Ross, Gordon & Bagnell 2011). Per round k:
1. BC on the bags' pairs plus every aggregated pair so far (RUN/round<k>/, the train command's
   Runner and TrainConfig, `--algo bc`);
2. that policy drives `--episodes` episodes of the fast footstep env on the `--worlds` suite (the
   same map, laser and refinement as the policy node), each state labelled with the scripted
   expert's action (learning.utils.collect_dagger_pairs: the expert takes over where the
   learner's set is infeasible, so an episode goes on past the first mistake);
3. the new pairs join RUN/dagger.npz (a "view" npz: `train --bags BAGS... RUN/dagger.npz` reads it).
After the last round a final BC on everything writes RUN/policy.pt (BC + DAgger). GAIL trains on
the aggregate with `gail-footstep train --algo gail --bags BAGS... RUN/dagger.npz`.

The labels come from the expert planner of the fast env (the world's exact geometry), so unlike
`train` this queries the expert while it learns: the bags stay the demonstrations, DAgger adds
expert-labelled learner states. RUN/dagger.json has per-round figures (pairs, takeovers, the
learner's own fast-env success before each aggregation).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from dataclasses import replace


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gail_footstep.commands.outdir import add_force_argument

    add_force_argument(parser)
    parser.add_argument(
        "--bags", nargs="+", required=True, metavar="PATH", help="bag dirs, .mcap files or dataset .npz files"
    )
    parser.add_argument(
        "--out", required=True, metavar="RUN", help="run folder (round<k>/, dagger.npz, dagger.json, policy.pt)"
    )
    parser.add_argument("--rounds", type=int, default=3, help="aggregation rounds (BC runs: rounds + 1)")
    parser.add_argument("--episodes", type=int, default=36, help="fast-env episodes per round (worlds cycled)")
    parser.add_argument("--worlds", default="worlds/train.yaml", help="suite the learner's episodes run on")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--bc-epochs", type=int, default=100, help="BC epochs of every round")
    parser.add_argument("--actor", choices=("cnn", "per_leg", "per_leg_bins"), default="per_leg_bins")
    parser.add_argument("--beta", type=float, default=0.0,
                        help="probability that the expert executes a set (labels are always the expert's)")


def run(args: argparse.Namespace) -> int:
    from gail_footstep.commands.outdir import claim_for

    claim_for(args, "dagger")
    import numpy as np
    import torch

    from gail_footstep.commands.train import _dataset_npz, merge_demos
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.observation import ViewConfig
    from gail_footstep.learning.policy import FootstepPolicy
    from gail_footstep.learning.runners import Runner, TrainConfig
    from gail_footstep.learning.runners.checkpoint import load_policy
    from gail_footstep.learning.storage import load_demos
    from gail_footstep.learning.utils import collect_dagger_pairs, save_view_npz
    from sim_bridge.worlds.spec import load_suite

    if args.rounds < 0 or args.episodes < 1 or args.bc_epochs < 1 or not 0.0 <= args.beta <= 1.0:
        print(
            "dagger: --rounds >= 0, --episodes >= 1, --bc-epochs >= 1 and --beta in [0, 1] are required",
            file=sys.stderr,
        )
        return 2
    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)
    view = ViewConfig()
    merge_args = argparse.Namespace(control=False, seed=args.seed)
    base = merge_demos([load_demos(p, view) for p in _dataset_npz(args.bags, args.out)], merge_args)
    # The bags' held-out episodes, as `train` splits them, stay the open-loop test of every round.
    base_train, heldout = base.split(TrainConfig().holdout_fraction, args.seed)
    worlds = [w.name for w in load_suite(args.worlds).worlds]
    env = FastFootstepEnv(FastEnvConfig(suite_path=args.worlds, view=view))
    agg_path = os.path.join(args.out, "dagger.npz")
    agg: dict | None = None
    log = {"bags": list(args.bags), "worlds": args.worlds, "rounds": [], "bag_pairs": len(base),
           "heldout_bag_pairs": len(heldout)}
    t0 = time.perf_counter()
    for k in range(args.rounds + 1):
        demos = base_train if agg is None else merge_demos([base_train, load_demos(agg_path, view)], merge_args)
        cfg = TrainConfig(algo="bc", seed=args.seed, actor=args.actor)
        cfg = replace(
            cfg, bc=replace(cfg.bc, epochs=args.bc_epochs, loss="bins" if args.actor == "per_leg_bins" else cfg.bc.loss)
        )
        run_dir = os.path.join(args.out, f"round{k}")
        runner = Runner(
            cfg,
            demos,
            None,
            run_dir,
            tensorboard=False,
            heldout=heldout,
            extra_config={"view": view.to_dict(), "bags": list(args.bags), "dagger_round": k, "action": "footstep"},
        )
        metrics = runner.train()
        entry = {"round": k, "train_pairs": metrics["train_pairs"], "heldout_pairs": metrics["heldout_pairs"],
                 "bc_time_s": round(metrics["train_time_s"], 1),
                 "foothold_error_median_cm": metrics.get("foothold_error_median_cm")}
        if k < args.rounds:
            policy = FootstepPolicy(load_policy(os.path.join(run_dir, "policy.pt")))
            t1 = time.perf_counter()
            pairs, stats = collect_dagger_pairs(env, policy.action, args.episodes, seed=args.seed + 1000 * (k + 1),
                                                worlds=worlds, beta=args.beta, progress=True)
            if agg is None:
                agg = pairs
            else:
                pairs["episode"] = pairs["episode"] + int(agg["episode"].max()) + 1
                agg = {key: np.concatenate([agg[key], pairs[key]]) for key in agg}
            tmp = agg_path + ".tmp.npz"
            save_view_npz(tmp, agg)
            os.replace(tmp, agg_path)
            entry.update({**stats, "new_pairs": int(len(pairs["action"])), "aggregated_pairs": int(len(agg["action"])),
                          "collect_time_s": round(time.perf_counter() - t1, 1)})
        log["rounds"].append(entry)
        print(f"[dagger] round {k}: " + ", ".join(f"{a}={b}" for a, b in entry.items() if a != "round"), flush=True)
    shutil.copyfile(os.path.join(args.out, f"round{args.rounds}", "policy.pt"), os.path.join(args.out, "policy.pt"))
    log["wall_time_s"] = round(time.perf_counter() - t0, 1)
    with open(os.path.join(args.out, "dagger.json"), "w") as f:
        json.dump(log, f, indent=2)
    print(f"[dagger] wrote {os.path.join(args.out, 'policy.pt')} and {agg_path} in {log['wall_time_s']} s")
    return 0
