"""`gail-footstep null-policy`: the null control, a policy that sees nothing and steps the mean step.

    gail-footstep null-policy --bags DATA... --out FILE

The control a learned planner must beat (shared/reference/gail.md: "always compare against a
no-demonstration control"). From the same demonstrations the learned policies train on it takes,
per leg, the mean and standard deviation of the expert's x displacement, and writes a policy file
of the per_leg_bins actor whose output ignores its input: every weight of its last layer (and of
its terrain score's) is zero, so that for every state and leg

    p(bin b) ~ exp(-(c_b - mean_x)^2 / (2 std_x^2))   (c_b the bin's dx, models.distributions),
    z = the mean dz.

Its most likely set moves each foot by the mean step (to the nearest 1 cm bin) whatever the map
shows; its samples spread like the demonstrations. It runs through the same decoding and the same
safety layer as any policy (`--policy FILE --safety none|verifier`), so a result of the safety layer
alone is what this control gets through it. DATA: what `train --bags` reads (bag folders, dataset
.npz files, `collect` folders). The shipped `null` is made this way (policies/README.md).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bags", nargs="+", required=True, metavar="DATA", help="the demonstrations (as train --bags)")
    parser.add_argument("--out", required=True, metavar="FILE", help="the policy file to write (must not exist)")


def null_payload(actions, view: dict) -> dict:
    """The policy file's payload (module doc) for expert actions (N, 8) [m] (torch or numpy)."""
    import torch

    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.runners.checkpoint import FORMAT_VERSION, POLICY_FORMAT

    a = torch.as_tensor(actions, dtype=torch.float32)
    map_shape = (2, int(view["n_x"]), int(view["n_y"]))
    ac = ActorCritic(8, 8, map_shape, 128, actor="per_leg_bins", view=view)
    ac.act_norm.fit(a)
    bins = ac.bins
    c = bins.centres()
    last = ac.actor_enc.mlp[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
        ac.actor_enc.local[-1].weight.zero_()  # no terrain score either
        ac.actor_enc.local[-1].bias.zero_()
        # one bias for all legs (the MLP is shared by the legs): the pooled mean and std of dx
        mean_x, std_x = float(a[:, 0::2].mean()), float(a[:, 0::2].std().clamp_min(bins.step_m))
        last.bias[:bins.n] = -0.5 * ((c - mean_x) / std_x) ** 2
    return {"format": POLICY_FORMAT, "version": FORMAT_VERSION, "algo": "null", "feet_dim": 8, "action_dim": 8,
            "map_shape": list(map_shape), "hidden": 128, "view": dict(view), "actor": "per_leg_bins",
            "bins": bins.to_dict(), "actor_critic": ac.state_dict(),
            "null": {"mean_dx_m": mean_x, "std_dx_m": std_x, "pairs": int(a.shape[0])}}


def run(args: argparse.Namespace) -> int:
    import os

    from gail_footstep.commands.train import _dataset_npz, merge_demos
    from gail_footstep.learning.observation import ViewConfig
    from gail_footstep.learning.runners.checkpoint import save_atomic
    from gail_footstep.learning.storage import load_demos

    if os.path.exists(args.out):
        print(f"null-policy: --out {args.out}: exists; refusing to overwrite it", file=sys.stderr)
        return 2
    import tempfile

    view = ViewConfig()
    with tempfile.TemporaryDirectory() as tmp:  # bags become a dataset here, not beside --out
        try:
            demos = merge_demos([load_demos(p, view) for p in _dataset_npz(args.bags, tmp)],
                                argparse.Namespace(control=False, seed=0))
        except (OSError, ValueError) as exc:
            print(f"null-policy: --bags: {exc}", file=sys.stderr)
            return 2
    payload = null_payload(demos.actions, view.to_dict())
    save_atomic(payload, args.out)
    n = payload["null"]
    print(
        f"null-policy: wrote {args.out}: every leg steps {100 * n['mean_dx_m']:.1f} cm (std "
        f"{100 * n['std_dx_m']:.1f} cm) "
        f"from {n['pairs']} pairs, whatever it sees"
    )
    return 0
