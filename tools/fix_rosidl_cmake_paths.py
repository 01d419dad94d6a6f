#!/usr/bin/env python3
"""Point the ROS 2 wheels' CMake export files at this virtual environment's include directories.

The ros-* wheels are built on a manylinux machine whose Python lives in /opt/python/cp311-cp311.
Each message package's `export_<pkg>__rosidl_generator_pyExport.cmake` keeps that machine's
Python and NumPy include directories in its INTERFACE_INCLUDE_DIRECTORIES, and CMake refuses an
imported target whose include directory does not exist, so no message package (tf2_msgs in this
workspace) can be built against the wheels until those paths name directories on this machine.

The tool reads every `share/*/cmake/*.cmake` file of the prefix (the virtual environment it runs
in, or --prefix) and, in each INTERFACE_INCLUDE_DIRECTORIES value, replaces an absolute directory
that does not exist:
- `.../include/pythonX.Y` by this interpreter's own include directory (where Python.h is);
- `.../lib/pythonX.Y/site-packages/<rest>` by `<prefix>/lib/pythonX.Y/site-packages/<rest>`
  (NumPy's headers, installed in the prefix).
Entries that exist, use a CMake variable or a generator expression are left as they are. It writes
only files inside the prefix (a link out of it is skipped), only when a value changes, and prints
one line per file it rewrote and one per directory it replaced; a second run finds nothing to
change and prints nothing. A missing directory that fits neither rule, or whose replacement does
not exist either, is an error naming the file and the directory, and nothing more is written.

Usage:  .venv/bin/python tools/fix_rosidl_cmake_paths.py [--prefix DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import sysconfig
import tempfile
from pathlib import Path

# set_target_properties(... INTERFACE_INCLUDE_DIRECTORIES "a;b;c" ...), one value per line.
_INCLUDE_DIRS = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')
_PY_INCLUDE = re.compile(r"/include/(python\d+\.\d+)$")
_SITE_PACKAGES = re.compile(r"/lib/(python\d+\.\d+)/site-packages/(.+)$")


class PathFixError(Exception):
    """A file or directory the tool cannot rewrite; the message names it and the problem."""


def _python_tag() -> str:
    return f"python{sys.version_info.major}.{sys.version_info.minor}"


def _replacement(entry: str, prefix: Path, python_include: Path, where: str) -> str:
    """The local directory for one missing include directory `entry` found in file `where`."""
    m = _PY_INCLUDE.search(entry)
    if m:
        if m.group(1) != _python_tag():
            raise PathFixError(f"{where}: {entry} is for {m.group(1)}, this interpreter is {_python_tag()}")
        if not (python_include / "Python.h").is_file():
            raise PathFixError(f"{where}: {entry} needs Python headers, but {python_include}/Python.h does not exist")
        return str(python_include)
    m = _SITE_PACKAGES.search(entry)
    if m:
        if m.group(1) != _python_tag():
            raise PathFixError(f"{where}: {entry} is for {m.group(1)}, this interpreter is {_python_tag()}")
        local = prefix / "lib" / m.group(1) / "site-packages" / m.group(2)
        if not local.is_dir():
            raise PathFixError(f"{where}: {entry} does not exist and neither does {local}")
        return str(local)
    raise PathFixError(f"{where}: include directory {entry} does not exist and is no Python or site-packages path")


def _fix_value(value: str, prefix: Path, python_include: Path, where: str, changes: list) -> str:
    out = []
    for entry in value.split(";"):
        if entry.startswith("/") and "$" not in entry and not Path(entry).exists():
            new = _replacement(entry, prefix, python_include, where)
            changes.append((entry, new))
            entry = new
        out.append(entry)
    return ";".join(out)


def fix_file(path: Path, prefix: Path, python_include: Path) -> list[tuple[str, str]]:
    """Rewrite `path` in place if any include directory in it needs it; the (old, new) directories."""
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PathFixError(f"{where}: cannot read: {exc}") from exc
    changes: list[tuple[str, str]] = []
    if "INTERFACE_INCLUDE_DIRECTORIES" not in text:
        return changes

    def sub(m: re.Match) -> str:
        return m.group(1) + _fix_value(m.group(2), prefix, python_include, where, changes) + m.group(3)

    new_text = _INCLUDE_DIRS.sub(sub, text)
    if changes:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(new_text)
            os.chmod(tmp, path.stat().st_mode & 0o7777)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return changes


def fix_prefix(prefix: Path, python_include: Path) -> dict[Path, list[tuple[str, str]]]:
    """Fix every CMake file under `prefix`/share/*/cmake; the changes made, by file."""
    prefix = prefix.resolve()
    if not (prefix / "pyvenv.cfg").is_file():
        raise PathFixError(f"{prefix}: not a virtual environment (no pyvenv.cfg); the tool edits only a venv")
    changed = {}
    for path in sorted((prefix / "share").glob("*/cmake/*.cmake")):
        real = path.resolve()
        if not real.is_relative_to(prefix):
            continue  # a link out of the venv: its target is not the venv's to edit
        if not path.is_file():
            continue
        changes = fix_file(real, prefix, python_include)
        if changes:
            changed[path] = changes
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--prefix", type=Path, default=Path(sys.prefix),
                        help="the virtual environment whose wheels to fix (default: the one running this tool)")
    args = parser.parse_args(argv)
    python_include = Path(sysconfig.get_paths()["include"])
    try:
        changed = fix_prefix(args.prefix, python_include)
    except PathFixError as exc:
        print(f"fix_rosidl_cmake_paths: {exc}", file=sys.stderr)
        return 1
    replaced: dict[str, str] = {}
    for path, changes in changed.items():
        print(f"fix_rosidl_cmake_paths: rewrote {path.relative_to(args.prefix.resolve())}")
        replaced.update(changes)
    for old, new in replaced.items():
        print(f"fix_rosidl_cmake_paths: {old} -> {new}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
