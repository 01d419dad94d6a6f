"""The `gail-footstep` command line: one entry point, one sub-command module per job.

Sub-commands are imported lazily so that `gail-footstep --help` and the `ros2` stand-in start fast
(torch and pybullet are only loaded by the commands that need them). Each module in
gail_footstep.commands defines `add_arguments(parser)` and `run(args) -> int`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module in gail_footstep.commands, one-line help). Hidden commands start with "_".
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("bench", "measure speed figures and write them as one flat JSON object"),
    "train": ("train", "train a footstep policy (GAIL or BC) from bags or a dataset .npz into RUN/"),
    "demo": ("demo", "the main job: run the ROS graph on a staircase and write outputs/demo/"),
    "record": ("record", "record expert demonstrations to rosbag2 bags, one per episode, plus a manifest"),
    "teach": ("teach", "a person picks the footholds on a web page; every episode to a bag (demonstrator: human)"),
    "perturb": ("perturb", "give collected demonstrations a person's noise: footholds 2-4 cm off, random keeps"),
    "bag": ("bag", "bag maintenance: `bag repair DIR` rebuilds a bag whose recorder was killed"),
    "collect": (
        "collect",
        "expert-labelled physics states in bulk: demonstrations, DART noise, DAgger (npz per episode)",
    ),
    "dagger": ("dagger", "aggregate expert labels on the states a BC policy visits in the fast env (DAgger rounds)"),
    "dataset": ("dataset", "extract training pairs (footstep or joint mode) from bags into an .npz"),
    "null-policy": (
        "null_policy",
        "write the null control: a policy that sees nothing and steps the demonstrations' mean step",
    ),
    "evaluate": ("evaluate", "run a footstep policy on every world of a suite and write metrics JSON (+ plots)"),
    "learning-curve": ("learning_curve", "closed-loop success on a suite against the number of demonstration pairs"),
    "results": ("results", "regenerate the results table: every policy on a suite + open-loop error (make results)"),
    "viz": ("viz", "relay the live graph to Foxglove (WebSocket server): map, scan, TF, URDF, footsteps"),
    "params": ("params", "list every node's ROS parameters with defaults, units and meaning"),
    "_ros2": ("ros2_standin", "stand-in for `ros2 run` / `ros2 pkg` / `ros2 launch` on the venv path"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gail-footstep",
        description="GAIL footstep planning for a simulated ANYmal-like quadruped on stairs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if name.startswith("_"):
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        importlib.import_module(f"gail_footstep.commands.{module_name}").add_arguments(p)
    return parser


USER_ERRORS = ("CheckpointError", "OutDirError", "BagRepairError", "GraphFailure")
"""Project errors (besides OSError, ValueError, KeyError) whose message is the one line to show."""


def _user_error(exc: BaseException) -> str | None:
    """The one-line message of a user error (a missing or corrupt file, a bad suite, world, policy
    or value), or None for anything else (a bug: its traceback is shown)."""
    if isinstance(exc, SystemExit):
        return exc.code if isinstance(exc.code, str) else None
    if isinstance(exc, KeyError):
        return str(exc.args[0]) if exc.args else "unknown name"
    if isinstance(exc, (OSError, ValueError)) or type(exc).__name__ in USER_ERRORS:
        return " ".join(str(exc).split()) or type(exc).__name__
    return None


def _run_command(name: str, module, args, debug: bool) -> int:
    """module.run(args); a user error is one line on stderr and exit code 2 (--debug: the traceback)."""
    try:
        return int(module.run(args) or 0)
    except (SystemExit, Exception) as exc:
        message = None if debug else _user_error(exc)
        if message is None:
            raise
        text = message if message.startswith(f"{name}:") else f"{name}: {message}"
        print(f"gail-footstep {text}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # any command: show the traceback of a user error
    argv = [a for a in argv if a != "--debug"]
    if argv and argv[0] == "_ros2":
        from gail_footstep.commands import ros2_standin

        return ros2_standin.main(argv[1:])
    # Parse only the command name first so that an unrelated broken command cannot break others.
    if argv and argv[0] in COMMANDS and not argv[0].startswith("_"):
        module_name, help_text = COMMANDS[argv[0]]
        module = importlib.import_module(f"gail_footstep.commands.{module_name}")
        parser = argparse.ArgumentParser(prog=f"gail-footstep {argv[0]}", description=help_text)
        module.add_arguments(parser)
        args = parser.parse_args(argv[1:])
        return _run_command(argv[0], module, args, debug)
    build_parser().parse_args(argv or ["--help"])
    return 2


if __name__ == "__main__":
    sys.exit(main())
