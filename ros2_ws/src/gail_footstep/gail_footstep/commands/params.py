"""`gail-footstep params [EXECUTABLE...] [--markdown]`: every node's ROS parameters, from the source.

Each node declares one parameter per field of its config dataclasses (sim_bridge.params.
declare_config), so the parameters, their defaults, units and meaning are the dataclasses' fields
and field docstrings. This command finds the nodes from the packages' console_scripts, the config
classes from each node module's `declare_config(self, Config)` calls, and the docstrings from the
classes' source, so the README's tables cannot drift from the code.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import importlib
import inspect
import textwrap
from importlib.metadata import distribution

from sim_bridge.params import parameter_fields

PACKAGES = ("sim_bridge", "elevation_map", "gail_footstep")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("executables", nargs="*", help="node executables (default: all)")
    parser.add_argument("--markdown", action="store_true", help="print Markdown tables (for the README)")


def node_modules() -> list[tuple[str, str, str]]:
    """(package, executable, module) of every node, from the console_scripts entry points."""
    out = []
    for package in PACKAGES:
        for ep in distribution(package).entry_points:
            if ep.group == "console_scripts" and ".nodes." in ep.value:
                out.append((package, ep.name, ep.value.split(":")[0]))
    return sorted(out)


def config_classes(module_name: str) -> list[type]:
    """The dataclasses a node module passes to declare_config, in the order it declares them."""
    module = importlib.import_module(module_name)
    tree = ast.parse(inspect.getsource(module))
    names: list[str] = []

    def is_declare(node) -> bool:
        return (
            isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) == "declare_config"
        )

    for node in ast.walk(tree):
        if is_declare(node) and len(node.args) >= 2 and isinstance(node.args[1], ast.Name):
            names.append(node.args[1].id)
        if isinstance(node, ast.GeneratorExp) and is_declare(node.elt):
            for gen in node.generators:
                if isinstance(gen.iter, ast.Tuple):
                    names += [e.id for e in gen.iter.elts if isinstance(e, ast.Name)]
    seen, classes = set(), []
    for name in names:
        cls = getattr(module, name, None)
        if dataclasses.is_dataclass(cls) and cls not in seen:
            seen.add(cls)
            classes.append(cls)
    return classes


@functools.lru_cache(maxsize=None)
def field_docs(cls: type) -> dict[str, str]:
    """Field name -> the string literal right after its annotation in the class body (a base
    dataclass's fields from its own body)."""
    docs = {}
    for base in reversed(cls.__mro__[1:]):
        if dataclasses.is_dataclass(base):
            docs.update(field_docs(base))
    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
    for stmt, nxt in zip(body, body[1:] + [None]):
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            if isinstance(nxt, ast.Expr) and isinstance(getattr(nxt, "value", None), ast.Constant):
                docs[stmt.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def _fmt_default(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(map(str, value)) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value).lower() if isinstance(value, bool) else repr(value)


def run(args: argparse.Namespace) -> int:
    nodes = node_modules()
    if args.executables:
        unknown = set(args.executables) - {exe for _, exe, _ in nodes}
        if unknown:
            print(f"unknown node executables: {sorted(unknown)}; known: {[exe for _, exe, _ in nodes]}")
            return 1
        nodes = [n for n in nodes if n[1] in args.executables]
    for package, exe, module in nodes:
        classes = config_classes(module)
        if args.markdown:
            print(f"#### `ros2 run {package} {exe}`\n")
            print("| parameter | default | meaning |\n|---|---|---|")
        else:
            print(f"{package} {exe}")
        for cls in classes:
            for name, value, owner, field_name in parameter_fields(cls):
                default = _fmt_default(value)
                doc = field_docs(owner).get(field_name, "")
                if args.markdown:
                    print(f"| `{name}` | `{default}` | {doc.replace('|', chr(92) + '|')} ({owner.__name__}) |")
                else:
                    print(f"  {name:28s} {default:18s} {doc}")
        print()
    return 0
