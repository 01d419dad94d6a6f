"""A stand-in for ros2cli's `ros2 run` and `ros2 pkg` on the venv path (no ros2cli wheels exist).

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
