"""`gail-footstep results`: the README's results table, regenerated (`make results`).

    gail-footstep results [--suite worlds/test.yaml] [--out outputs/results] [--via inproc|ros]
                          [--runs gail:none bc:none null:none gail:verifier bc:verifier null:verifier expert]
                          [--episodes 3] [--jobs 2] [--heldout DIR] [--readme README.md --figure docs/results.png]

1. Every run (a planner and its safety layer: POLICY[:none|verifier]; "expert" alone) is one
   `gail-footstep evaluate` of the suite, --episodes per world (episode 0 from the suite's start,
   the others jittered), --jobs episodes at a time: OUT/<label>.json, OUT/<label>.log. The planners
   are the shipped policies by name (gail, bc, null: the null control, a constant mean step that
   sees nothing) or policy files; the layers: none (the policy alone) or the veto-only verifier
   (learning.safety), whose changes are counted per foothold.
2. Open-loop error on held-out expert states: the expert's demonstrations on the suite's worlds
   (never trained on; recorded once with `gail-footstep record --via inproc --seed 1000` into
   --heldout when it has no manifest yet). Footstep mode: the median over (state, leg) of
   ||(x, z) policy - (x, z) expert|| [cm] (learning.algorithms.bc.foothold_error_m, the trainer's
   figure); joint mode: the RMS over pairs and joints of Delta q policy - Delta q expert [rad].
3. OUT/results.md (the table), OUT/results.json (every figure), OUT/results.png (rates per run);
   with --readme the table replaces the text between `<!-- results:begin -->` and
   `<!-- results:end -->` of that file.

The reference row is the report's own figure (Gazebo, ROS 1): 4 of 7 unseen staircases ascended and
descended, with no safety layer, nothing else measured.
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
DEFAULT_RUNS = ("gail:none", "bc:none", "null:none", "gail:verifier", "bc:verifier", "null:verifier", "expert")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gail_footstep.commands.outdir import add_force_argument

    add_force_argument(parser)
    parser.add_argument("--suite", default="worlds/test.yaml", help="suite YAML file")
    parser.add_argument("--out", default="outputs/results", help="output directory")
    parser.add_argument("--via", default="inproc", choices=("inproc", "ros"),
                        help="physics in one process (default) or through the ROS graph")
    parser.add_argument(
        "--runs",
        nargs="+",
        default=list(DEFAULT_RUNS),
        help="POLICY[:none|verifier] ('expert', shipped names or policy files; default layer: verifier)",
    )
    parser.add_argument("--episodes", type=int, default=3, help="episodes per world (--via inproc)")
    parser.add_argument("--jobs", type=int, default=2, help="episodes run at once within an evaluation")
    parser.add_argument("--heldout", default=".cache_bags/heldout_test",
                        help="held-out expert bags of the suite (recorded here when missing)")
    parser.add_argument("--max-sim-time", type=float, default=600.0, help="sim-time limit per episode [s]")
    parser.add_argument("--reuse", action="store_true",
                        help="keep OUT/<label>.json where it exists for the same suite, run, episodes and --via")
    parser.add_argument("--readme", help="rewrite the results block of this file")
    parser.add_argument("--figure", help="also copy results.png here (the picture the --readme block shows)")


def parse_run(spec: str) -> tuple[str, str]:
    """(policy, safety) of 'POLICY[:none|verifier]' ('expert' has no layer: '-')."""
    policy, _, safety = spec.partition(":")
    if policy == "expert":
        return policy, "-"
    safety = safety or "verifier"
    if safety not in ("none", "verifier"):
        raise SystemExit(f"results: --runs {spec!r}: the safety layer must be none or verifier")
    return policy, safety


def _label(policy: str, safety: str = "-") -> str:
    name = Path(policy).parent.name if policy.endswith(".pt") else policy
    return name if safety == "-" else f"{name}+{safety}"


def _evaluate_all(args, out: Path) -> dict:
    """(policy, safety) -> evaluate JSON, one evaluation after the other, each with --jobs."""
    done = {}
    for spec in args.runs:
        policy, safety = parse_run(spec)
        name = _label(policy, safety)
        path = out / f"{name}.json"
        if args.reuse and path.exists():
            old = json.loads(path.read_text())
            if (old.get("policy"), old.get("safety"), old.get("via"), old.get("suite"),
                    old["summary"].get("episodes", 1)) == (policy, safety, args.via, _suite_name(args.suite),
                                                           args.episodes if args.via == "inproc" else 1):
                done[(policy, safety)] = old
                print(f"[results] {name}: reusing {path}", flush=True)
                continue
        cmd = [sys.executable, "-m", "gail_footstep.cli", "evaluate", "--suite", args.suite, "--policy", policy,
               "--via", args.via, "--json", str(path), "--max-sim-time", str(args.max_sim_time)]
        if safety != "-":
            cmd += ["--safety", safety]
        if args.via == "inproc":
            cmd += ["--episodes", str(args.episodes), "--jobs", str(args.jobs)]
        t0 = time.perf_counter()
        print(f"[results] evaluating {name} on {args.suite} (--via {args.via}); log {out / f'{name}.log'}", flush=True)
        with open(out / f"{name}.log", "w") as log:
            rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
        if rc != 0:
            raise SystemExit(f"[results] evaluate {name} failed (exit {rc}); see {out / f'{name}.log'}")
        done[(policy, safety)] = json.loads(path.read_text())
        s = done[(policy, safety)]["summary"]
        print(f"[results] {name}: traversed {s['traversed_rate']}, fell {s['fall_rate']} "
              f"({time.perf_counter() - t0:.0f} s wall)", flush=True)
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


LAYER = {"-": "-", "none": "none", "verifier": "verifier (veto only)"}


def fingerprint(path: str) -> str:
    """The first 12 hex digits of the file's SHA-256: which policy file a table measured."""
    import hashlib

    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()[:12]


def fingerprint_line(files: dict) -> str:
    """'Policy files: `gail` sha256 <12 hex>, ...' for {name: path} (a test compares the README's
    line with the shipped files, so a table older than its policies fails)."""
    return "Policy files: " + ", ".join(f"`{n}` sha256 {fingerprint(p)}" for n, p in files.items()) + "."


def table(evals: dict, errors: dict, suite: str, via: str, episodes: int, files: dict | None = None) -> str:
    """The Markdown table: the report first, then each run in the order asked for; `files`
    ({name: policy file}) adds the fingerprint line under it."""
    head = (
        "| planner | safety layer | traversed | falls | stalls | ascended | descended | footholds the layer changed "
        "(median move) | edge distance p01 | open-loop error (held-out expert states) |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = [
        "| the report (Gazebo, ROS 1; human demonstrations) | none | 4/7 (ascended and descended) | - | - | - | - | - "
        "| - | not measured |"
    ]
    for (policy, safety), ev in evals.items():
        recs, s = ev["worlds"], ev["summary"]
        e = errors.get(policy)
        if e is None:
            err = "-"
        else:
            err = (
                f"{e['value']:.1f} cm (median)"
                if e["kind"] == "foothold_median_cm"
                else f"{e['value']:.3f} rad (dq RMS)"
            )
        p01 = f"{100 * s['edge_distance_p01_m']:.1f} cm" if s.get("edge_distance_p01_m") is not None else "-"
        if safety == "verifier" and "footholds_changed_fraction" in s:
            changed = f"{100 * s['footholds_changed_fraction']:.0f} % ({100 * s['foothold_move_median_m']:.1f} cm)"
        else:
            changed = "-" if safety == "-" else "0 % (none)"
        name = "scripted expert (privileged geometry)" if policy == "expert" else _label(policy)
        if policy == "null":
            name = "null control (constant mean step, sees nothing)"
        rows.append(
            f"| {name} | {LAYER[safety]} | **{_count(recs, 'traversed')}** | {_count(recs, 'fell')} | "
            f"{_count(recs, 'stalled')} | {_count(recs, 'ascended')} | {_count(recs, 'descended')} | {changed} | "
            f"{p01} | {err} |"
        )
    eps = f"{episodes} episodes per world (episode 0 from the suite's start, the others jittered)" if episodes > 1 \
        else "one episode per world"
    tail = f"\n{fingerprint_line(files)}\n" if files else ""
    return (f"On {suite}, `--via {via}`, {eps}, the policy's most likely set "
            f"(`make results`, {time.strftime('%Y-%m-%d')}):\n\n" + head + "\n".join(rows) + "\n" + tail)


def plot(evals: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    keys = ("traversed", "fell", "stalled")
    names = [_label(p, s) for p, s in evals]
    fig, ax = plt.subplots(figsize=(9, 3.6))
    w = 0.8 / len(keys)
    for i, k in enumerate(keys):
        vals = []
        for ev in evals.values():
            v = [r[k] for r in ev["worlds"] if r.get(k) is not None]
            vals.append(np.mean(v) if v else 0.0)
        ax.bar(np.arange(len(names)) + (i - 1) * w, vals, w, label=k)
    ax.axhline(4 / 7, color="0.4", ls="--", lw=1, label="report: 4/7")
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction of episodes")
    ax.legend(fontsize=7, ncol=4, loc="upper right")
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
    from gail_footstep.commands.outdir import claim_for

    out = claim_for(args, "results")
    runs = [parse_run(r) for r in args.runs]
    learned = sorted({p for p, _ in runs if p not in ("expert", "null")})
    heldout = _heldout_bags(args) if learned else None
    evals = _evaluate_all(args, out)
    evals = {r: evals[r] for r in runs}  # the order asked for
    errors = open_loop_errors(learned, heldout, out) if learned else {}
    from gail_footstep.learning.policy import resolve_policy_path

    files = {_label(p): resolve_policy_path(p) for p in dict.fromkeys(p for p, _ in runs) if p != "expert"}
    md = table(evals, errors, args.suite, args.via, args.episodes if args.via == "inproc" else 1, files)
    (out / "results.md").write_text(md)
    (out / "results.json").write_text(
        json.dumps(
            {
                "suite": args.suite,
                "via": args.via,
                "open_loop": errors,
                "summaries": {_label(p, s): e["summary"] for (p, s), e in evals.items()},
            },
            indent=2,
        )
    )
    plot(evals, out / "results.png")
    figure = out / "results.png"
    if args.figure:
        import shutil

        figure = Path(shutil.copyfile(out / "results.png", args.figure))
    if args.readme:
        rewrite_block(args.readme, md + f"\n![rates per run]({os.path.relpath(figure, Path(args.readme).parent)})\n")
    print(md)
    print(f"[results] wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'results.png'} "
          f"in {time.perf_counter() - t0:.0f} s wall")
    return 0
