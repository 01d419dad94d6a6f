"""Dependencies run one way (STYLE.md 15): sim_bridge <- elevation_map <- gail_footstep, no cycle
between gail_footstep's subpackages, and every ROS package a module imports is declared in its
package.xml. Read from the source with ast (imports inside functions count too)."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws/src"
PACKAGES = ("sim_bridge", "elevation_map", "gail_footstep")
LAYER = {"sim_bridge": 0, "elevation_map": 1, "gail_footstep": 2}


def _imports(path: Path) -> list[tuple[str, int]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
    return out


def _modules(package: str):
    root = SRC / package / package
    for path in sorted(root.rglob("*.py")):
        yield path, path.relative_to(root).parts


def _is_ros_package(name: str) -> bool:
    return name.endswith(("_msgs", "_srvs", "_interfaces")) or name in ("rclpy", "ament_index_python")


@pytest.mark.parametrize("package", PACKAGES)
def test_a_package_imports_no_higher_layer_and_declares_its_ros_imports(package):
    declared = {d.text for d in ET.parse(SRC / package / "package.xml").getroot().iter() if d.tag.endswith("depend")}
    wrong, undeclared = [], []
    for path, _ in _modules(package):
        for module, line in _imports(path):
            top = module.split(".")[0]
            if top in LAYER and LAYER[top] > LAYER[package]:
                wrong.append(f"{path.name}:{line} imports {module}")
            if (top in LAYER and top != package or _is_ros_package(top)) and top not in declared:
                undeclared.append(f"{path.name}:{line} imports {top}")
    assert not wrong, wrong
    assert not undeclared, f"not in {package}/package.xml: {undeclared}"


def test_gail_footstep_subpackages_import_each_other_without_a_cycle():
    """The graph of gail_footstep.<subpackage> -> gail_footstep.<subpackage> imports is acyclic
    (the top-level modules cli, conversions and closed_loop count as their own nodes)."""
    root = SRC / "gail_footstep/gail_footstep"

    def unit(parts: tuple[str, ...]) -> str:
        return parts[0] if (root / parts[0]).is_dir() else parts[0].removesuffix(".py")

    edges: dict[str, set[str]] = defaultdict(set)
    for path, parts in _modules("gail_footstep"):
        src = unit(parts)
        for module, _ in _imports(path):
            mp = module.split(".")
            if mp[0] == "gail_footstep" and len(mp) >= 2 and unit((mp[1],)) != src:
                edges[src].add(unit((mp[1],)))
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]) -> None:  # depth-first; 1 = on the stack, 2 = done
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            assert state.get(nxt) != 1, f"import cycle: {' -> '.join(stack + [node, nxt])}"
            if nxt not in state:
                visit(nxt, stack + [node])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    assert {"nodes", "commands", "learning", "evaluation"} <= set(edges)  # the walk saw the tree
