"""`gail-footstep results`: the README's results table, regenerated (`make results`).

    gail-footstep results [--suite worlds/test.yaml] [--out outputs/results] [--via inproc|ros]
                          [--policies expert gail bc gail-joint bc-joint] [--jobs 2]
                          [--heldout DIR] [--readme README.md --figure docs/results.png]

1. Every policy (the scripted expert, the shipped policies by name, or policy files) runs on every
   world of the suite with `gail-footstep evaluate` (one process per policy, --jobs at a time):
   OUT/<policy>.json, OUT/<policy>.log, side profiles in OUT/plots/<policy>/.
2. Open-loop error on held-out expert states: the expert's demonstrations on the suite's worlds
   (never trained on; recorded once with `gail-footstep record --via inproc --seed 1000` into
   --heldout when it has no manifest yet). Footstep mode: the median over (state, leg) of
   ||(x, z) policy - (x, z) expert|| [cm] (learning.algorithms.bc.foothold_error_m, the trainer's
   figure); joint mode: the RMS over pairs and joints of Delta q policy - Delta q expert [rad]
   (the joint trainer's dq_error_rms_rad).
3. OUT/results.md (the table), OUT/results.json (every figure), OUT/results.png (rates per policy);
   with --readme the table replaces the text between `<!-- results:begin -->` and
   `<!-- results:end -->` of that file.

The reference row is the report's own figure (Gazebo, ROS 1): 4 of 7 unseen staircases ascended and
descended, nothing else measured.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
DEFAULT_POLICIES = ("expert", "gail", "bc", "gail-joint", "bc-joint")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="worlds/test.yaml", help="suite YAML file")
    parser.add_argument("--out", default="outputs/results", help="output directory")
    parser.add_argument("--via", default="inproc", choices=("inproc", "ros"),
                        help="physics in one process (default) or through the ROS graph")
    parser.add_argument("--policies", nargs="+", default=list(DEFAULT_POLICIES),
                        help="'expert', shipped names or policy files")
    parser.add_argument("--jobs", type=int, default=2, help="evaluations run at once")
    parser.add_argument("--heldout", default=".cache_bags/heldout_test",
                        help="held-out expert bags of the suite (recorded here when missing)")
    parser.add_argument("--max-sim-time", type=float, default=600.0,
                        help="sim-time limit per world [s] (evaluate's default: updown02 takes 401-480 s)")
    parser.add_argument("--reuse", action="store_true",
                        help="keep OUT/<policy>.json where it exists for the same suite, policy and --via")
    parser.add_argument("--readme", help="rewrite the results block of this file")
    parser.add_argument("--figure", help="also copy results.png here (the picture the --readme block shows)")


def _label(policy: str) -> str:
    return Path(policy).parent.name if policy.endswith(".pt") else policy


def _evaluate_all(args, out: Path) -> dict:
    """policy -> evaluate JSON, --jobs processes at a time."""
    queue, running, done = [], [], {}
    for policy in args.policies:
        path = out / f"{_label(policy)}.json"
        if args.reuse and path.exists():
            old = json.loads(path.read_text())
            if old.get("policy") == policy and old.get("via") == args.via and old.get("suite") == _suite_name(args.suite):
                done[policy] = old
                print(f"[results] {policy}: reusing {path}", flush=True)
                continue
        queue.append(policy)
    while queue or running:
        while queue and len(running) < max(1, args.jobs):
            policy = queue.pop(0)
            name = _label(policy)
            cmd = [sys.executable, "-m", "gail_footstep.cli", "evaluate", "--suite", args.suite, "--policy", policy,
                   "--via", args.via, "--json", str(out / f"{name}.json"), "--plots", str(out / "plots" / name),
                   "--max-sim-time", str(args.max_sim_time)]
            log = open(out / f"{name}.log", "w")
            running.append((policy, name, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), log, time.perf_counter()))
            print(f"[results] evaluating {policy} on {args.suite} (--via {args.via}); log {out / f'{name}.log'}", flush=True)
        for item in list(running):
            policy, name, proc, log, t0 = item
            if proc.poll() is None:
                continue
            running.remove(item)
            log.close()
            if proc.returncode != 0:
                raise SystemExit(f"[results] evaluate {policy} failed (exit {proc.returncode}); see {out / f'{name}.log'}")
            done[policy] = json.loads((out / f"{name}.json").read_text())
            s = done[policy]["summary"]
            print(f"[results] {policy}: traversed {s['traversed_rate']}, fell {s['fall_rate']} "
                  f"({time.perf_counter() - t0:.0f} s wall)", flush=True)
        time.sleep(1.0)
    return done


def _suite_name(path: str) -> str:
    from sim_bridge.worlds.spec import load_suite

    return load_suite(path).name


def _heldout_bags(args) -> str:
    manifest = Path(args.heldout) / "manifest.json"
    if not manifest.exists():
        print(f"[results] recording held-out expert bags of {args.suite} into {args.heldout}", flush=True)
        cmd = [sys.executable, "-m", "gail_footstep.cli", "record", "--suite", args.suite, "--out", args.heldout,
               "--via", "inproc", "--seed", "1000"]
        if subprocess.run(cmd).returncode != 0:
            raise SystemExit(f"[results] `{' '.join(cmd[2:])}` failed")
    return args.heldout


def open_loop_errors(policies: list[str], heldout: str, work: Path) -> dict:
    """policy -> {"kind", "value", "pairs"} on the held-out bags (module doc); the expert is skipped."""
    import torch

    from gail_footstep.data.dataset import build_dataset, expand_inputs, write_dataset
    from gail_footstep.learning.algorithms.bc import foothold_error_m
    from gail_footstep.learning.joint_policy import JointPolicy, policy_mode
    from gail_footstep.learning.policy import FootstepPolicy, resolve_policy_path
    from gail_footstep.learning.runners.checkpoint import load_policy
    from gail_footstep.learning.storage import load_demos
    from gail_footstep.learning.storage.joint_demos import _to_demos, concat_episodes, joint_demo_arrays, view_arrays

    torch.set_num_threads(1)
    footstep_npz, joint_arrays, out = None, None, {}
    for policy in policies:
        if policy == "expert":
            continue
        payload = load_policy(resolve_policy_path(policy))
        with torch.no_grad():
            if policy_mode(payload) == "joint":
                jp = JointPolicy(payload)
                if joint_arrays is None:
                    joint_arrays = concat_episodes([joint_demo_arrays(b) for b in expand_inputs([heldout])])
                demos = _to_demos(view_arrays(joint_arrays, jp.view, jp.joint.stack))
                err = jp.ac.act_mean(demos.obs) - demos.actions
                out[policy] = {"kind": "dq_rms_rad", "value": float(err.pow(2).mean().sqrt()), "pairs": len(demos)}
            else:
                fp = FootstepPolicy(payload)
                if footstep_npz is None:
                    arrays, _ = build_dataset([heldout], "footstep", cache_dir="default")
                    footstep_npz = write_dataset(str(work / "heldout_footstep.npz"), arrays)
                demos = load_demos(str(footstep_npz), fp.view)
                e = foothold_error_m(fp.ac, demos)
                out[policy] = {"kind": "foothold_median_cm", "value": 100.0 * float(e.median()), "pairs": len(demos)}
    return out


def _count(records: list[dict], key: str) -> str:
    vals = [r[key] for r in records if r.get(key) is not None]
    return f"{sum(bool(v) for v in vals)}/{len(vals)}" if vals else "-"


def table(evals: dict, errors: dict, suite: str, via: str) -> str:
    head = ("| policy | mode | traversed | ascended | descended | falls | edge distance p01 | open-loop error "
            "(held-out expert states) |\n|---|---|---|---|---|---|---|---|\n")
    rows = []
    for policy, ev in evals.items():
        recs, s = ev["worlds"], ev["summary"]
        kind = errors.get(policy, {}).get("kind")
        mode = "expert (privileged)" if policy == "expert" else ("joint" if kind == "dq_rms_rad" else "footstep")
        if policy in errors:
            e = errors[policy]
            err = f"{e['value']:.1f} cm (median)" if e["kind"] == "foothold_median_cm" else f"{e['value']:.3f} rad (dq RMS)"
        else:
            err = "-"
        p01 = f"{100 * s['edge_distance_p01_m']:.1f} cm" if s.get("edge_distance_p01_m") is not None else "-"
        rows.append(f"| {_label(policy)} | {mode} | {_count(recs, 'traversed')} | {_count(recs, 'ascended')} | "
                    f"{_count(recs, 'descended')} | {_count(recs, 'fell')} | {p01} | {err} |")
    rows.append("| the report (Gazebo, ROS 1) | footstep | 4/7 (ascended and descended) | - | - | - | - | not measured |")
    return (f"On {suite}, `--via {via}`, one episode per world, the policy's mean action "
            f"(`make results`, {time.strftime('%Y-%m-%d')}):\n\n" + head + "\n".join(rows) + "\n")


def plot(evals: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    keys = ("traversed", "ascended", "descended", "fell")
    names = [_label(p) for p in evals]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    w = 0.8 / len(keys)
    for i, k in enumerate(keys):
        vals = []
        for ev in evals.values():
            v = [r[k] for r in ev["worlds"] if r.get(k) is not None]
            vals.append(np.mean(v) if v else 0.0)
        ax.bar(np.arange(len(names)) + (i - 1.5) * w, vals, w, label=k)
    ax.axhline(4 / 7, color="0.4", ls="--", lw=1, label="report: 4/7")
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction of worlds")
    ax.legend(fontsize=7, ncol=5, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def rewrite_block(path: str, block: str) -> None:
    """Replace the text between BEGIN and END in `path` (ValueError naming the file when absent)."""
    text = Path(path).read_text()
    if BEGIN not in text or END not in text:
        raise ValueError(f"{path}: no '{BEGIN}' ... '{END}' block to rewrite")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    Path(path).write_text(f"{head}{BEGIN}\n{block}{END}{tail}")


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    out = Path(args.out)
    (out / "plots").mkdir(parents=True, exist_ok=True)
    learned = [p for p in args.policies if p != "expert"]
    heldout = _heldout_bags(args) if learned else None
    evals = _evaluate_all(args, out)
    evals = {p: evals[p] for p in args.policies}  # the order asked for
    errors = open_loop_errors(learned, heldout, out) if learned else {}
    md = table(evals, errors, args.suite, args.via)
    (out / "results.md").write_text(md)
    (out / "results.json").write_text(json.dumps({"suite": args.suite, "via": args.via, "open_loop": errors,
                                                  "summaries": {p: e["summary"] for p, e in evals.items()}}, indent=2))
    plot(evals, out / "results.png")
    figure = out / "results.png"
    if args.figure:
        import shutil

        figure = Path(shutil.copyfile(out / "results.png", args.figure))
    if args.readme:
        rewrite_block(args.readme, md + f"\n![rates per policy]({os.path.relpath(figure, Path(args.readme).parent)})\n")
    print(md)
    print(f"[results] wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'results.png'} "
          f"in {time.perf_counter() - t0:.0f} s wall")
    return 0
