"""A stand-in for ros2cli's `ros2 run`, `ros2 pkg` and `ros2 launch` on the venv path (no ros2cli,
launch or launch_ros wheels exist).

`ros2 launch PKG FILE [name:=value ...]` reads a YAML launch file from <share>/PKG/launch/ (or a
path) with sim_bridge.launch_files, which interprets the subset of the format the packages' files
use, and runs each node with `ros2 run` in its own process group, its output on this terminal as
launch's output=screen. Ctrl-C (or SIGTERM) sends SIGINT to every node, then SIGKILL to those
still running after 10 s. A node that exits is reported and the others keep running, as in launch.

It resolves executables exactly as ros2run does: the package's prefix comes from the ament index
(the first entry of AMENT_PREFIX_PATH holding share/ament_index/resource_index/packages/<pkg>), and
the executable is a file in <prefix>/lib/<pkg>/ with the execute bit. The bash wrapper
(scripts/ros2) hands over to a real `ros2` when one is on PATH, so this never shadows ros2cli.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys

from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_packages_with_prefixes


def _executables(package: str) -> list[str]:
    lib = os.path.join(get_package_prefix(package), "lib", package)
    if not os.path.isdir(lib):
        return []
    return sorted(
        f for f in os.listdir(lib) if os.path.isfile(os.path.join(lib, f)) and os.access(os.path.join(lib, f), os.X_OK)
    )


def _launch_path(args) -> str:
    from ament_index_python.packages import get_package_share_directory

    if args.launch_file_name is None or ":=" in args.launch_file_name:  # `ros2 launch path/file.yaml [args]`
        if args.launch_file_name is not None:
            args.launch_arguments.insert(0, args.launch_file_name)
        return args.package_name
    return os.path.join(get_package_share_directory(args.package_name), "launch", args.launch_file_name)


def _launch(args) -> int:
    import signal
    import subprocess
    import time

    from sim_bridge.launch_files import LaunchFileError, load, parse_launch_arguments
    from sim_bridge.processes import param_override

    try:
        path = _launch_path(args)
        nodes = load(path, parse_launch_arguments(args.launch_arguments))
    except LaunchFileError as exc:
        print(f"ros2 launch: {exc}", file=sys.stderr)
        return 2
    commands = []
    for n in nodes:
        cmd = ["ros2", "run", n.package, n.executable, "--ros-args", *n.ros_args()]
        if n.namespace:
            cmd += ["-r", "/clock:=clock"]  # the graph's clock is in its namespace (sim_bridge.topics)
        for key, value in n.params.items():
            cmd += ["-p", param_override(key, value)]
        commands.append((f"{n.executable}-{len(commands) + 1}", cmd))
    if args.print:
        for name, cmd in commands:
            print(f"{name}: {shlex.join(cmd)}")
        return 0
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    procs = []
    for name, cmd in commands:
        procs.append((name, subprocess.Popen(cmd, start_new_session=True)))
        print(f"[INFO] [launch]: process started with pid [{procs[-1][1].pid}]: {name}", flush=True)
    reported = set()
    while stop["signal"] is None and any(p.poll() is None for _, p in procs):
        for name, p in procs:
            if p.poll() is not None and name not in reported:
                reported.add(name)
                print(f"[INFO] [launch]: process has finished [{name}]: exit code {p.returncode}", flush=True)
        time.sleep(0.1)
    for _, p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 10.0
    for name, p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            print(f"[WARNING] [launch]: {name} still running after SIGINT; SIGKILL", flush=True)
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()
    return 0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description="Stand-in for ros2cli on the venv path: `ros2 run` and `ros2 pkg` only. "
        "The Docker image (ros:jazzy) has the real ros2.",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    run_p = sub.add_parser("run", help="run an executable of a package")
    run_p.add_argument("--prefix", help="prefix command, e.g. 'gdb -ex run --args'")
    run_p.add_argument("package_name")
    run_p.add_argument("executable_name")
    run_p.add_argument("argv", nargs=argparse.REMAINDER, help="passed on to the executable")
    pkg_p = sub.add_parser("pkg", help="list packages or their executables")
    pkg_sub = pkg_p.add_subparsers(dest="pkg_verb", metavar="PKG_VERB")
    pkg_sub.add_parser("list", help="packages in the ament index")
    exe_p = pkg_sub.add_parser("executables", help="executables of one or all packages")
    exe_p.add_argument("package_name", nargs="?")
    prefix_p = pkg_sub.add_parser("prefix", help="install prefix of a package")
    prefix_p.add_argument("package_name")
    launch_p = sub.add_parser("launch", help="run a YAML launch file (the subset in sim_bridge.launch_files)")
    launch_p.add_argument("package_name", help="package whose share/<pkg>/launch/ holds the file, or the file's path")
    launch_p.add_argument("launch_file_name", nargs="?", help="file name in the package's launch folder")
    launch_p.add_argument("launch_arguments", nargs="*", metavar="name:=value")
    launch_p.add_argument("--print", action="store_true", help="print the nodes' command lines and exit")
    args = parser.parse_args(argv)

    try:
        if args.verb == "run":
            exes = _executables(args.package_name)
            if args.executable_name not in exes:
                print(
                    f"No executable found: '{args.executable_name}' in package '{args.package_name}'", file=sys.stderr
                )
                return 1
            path = os.path.join(get_package_prefix(args.package_name), "lib", args.package_name, args.executable_name)
            cmd = (shlex.split(args.prefix) if args.prefix else []) + [path] + list(args.argv)
            os.execvp(cmd[0], cmd)
        if args.verb == "launch":
            return _launch(args)
        if args.verb == "pkg" and args.pkg_verb == "list":
            for name in sorted(get_packages_with_prefixes()):
                print(name)
            return 0
        if args.verb == "pkg" and args.pkg_verb == "executables":
            names = [args.package_name] if args.package_name else sorted(get_packages_with_prefixes())
            for name in names:
                for exe in _executables(name):
                    print(f"{name} {exe}")
            return 0
        if args.verb == "pkg" and args.pkg_verb == "prefix":
            print(get_package_prefix(args.package_name))
            return 0
    except PackageNotFoundError:
        print(f"Package not found: '{getattr(args, 'package_name', '')}'", file=sys.stderr)
        return 1
    parser.print_help()
    return 2
