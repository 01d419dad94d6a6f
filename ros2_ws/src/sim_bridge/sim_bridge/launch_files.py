"""ROS 2 launch files in the YAML format, read without launch_ros (it has no wheels here).

`ros2 launch` in the Docker image runs the packages' launch files with the real launch_ros. On the
pip path the `ros2 launch` stand-in (gail_footstep.commands.ros2_standin) and the graph runners
read the same files with `load()`, which interprets the subset of the format the files use:

    launch:
      - arg: {name, default, description}          declared arguments; `name:=value` overrides
      - node: {pkg, exec, name, namespace, param, remap, if, unless}
          param: [{name, value} | {from: params.yaml}]
          remap: [{from, to}]
      - group: [push_ros_namespace: {namespace}, set_parameter: {name, value}, ...entities]
      - include: {file, arg: [{name, value}], if, unless}   arguments pass into the included file
    if / unless: the entity is skipped unless / when the (substituted) value is true ("true" or
    "1"; "false" or "0" is false, anything else an error), as launch's conditions
    substitutions in any string: $(var NAME), $(find-pkg-share PKG), $(dirname), $(env NAME)

A parameter value is read as YAML, as launch_ros does ("true" -> True, "0.5" -> 0.5). A group's
pushed namespace and set parameters apply to the entities after them in that group, including
included files. Anything outside the subset is a LaunchFileError naming the file and the entity, so
a file the stand-in cannot run fails at once instead of starting half a graph. Pure Python: no
rclpy; sim_bridge.processes starts the nodes.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml


class LaunchFileError(ValueError):
    """A launch file outside the supported subset, or a bad argument; the message is one line."""


@dataclass(frozen=True)
class NodeLaunch:
    """One node of a launch file, resolved."""

    package: str
    executable: str
    name: str = ""
    """Node name (-r __node:=), "" = the executable's own."""
    namespace: str = ""
    """Absolute namespace, "" = the root."""
    params: dict = field(default_factory=dict)
    """-p name:=value, in order (set_parameter values first, then the node's own)."""
    param_files: tuple[str, ...] = ()
    """--params-file paths."""
    remaps: tuple[tuple[str, str], ...] = ()
    """-r from:=to."""

    def ros_args(self) -> list[str]:
        """The --ros-args tail of the command line (after the -p parameters NodeProcess adds)."""
        out: list[str] = []
        if self.name:
            out += ["-r", f"__node:={self.name}"]
        if self.namespace:
            out += ["-r", f"__ns:={self.namespace}"]
        for path in self.param_files:
            out += ["--params-file", path]
        for src, dst in self.remaps:
            out += ["-r", f"{src}:={dst}"]
        return out


_SUBST = re.compile(r"\$\((\S+)(?:\s+([^)]*))?\)")


@dataclass
class _Scope:
    path: Path
    args: dict[str, str]
    namespace: str = ""
    set_params: dict = field(default_factory=dict)
    declared: set = field(default_factory=set)


def _where(scope: _Scope, what: str) -> str:
    return f"{scope.path}: {what}"


def _subst(value, scope: _Scope) -> str:
    text = str(value)

    def one(m: re.Match) -> str:
        kind, arg = m.group(1), (m.group(2) or "").strip()
        if kind == "var":
            if arg not in scope.args:
                raise LaunchFileError(_where(scope, f"$(var {arg}): no such argument (declared: {sorted(scope.args)})"))
            return scope.args[arg]
        if kind == "find-pkg-share":
            from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

            try:
                return get_package_share_directory(arg)
            except PackageNotFoundError:
                raise LaunchFileError(_where(scope, f"$(find-pkg-share {arg}): package not found")) from None
        if kind == "dirname":
            return str(scope.path.parent)
        if kind == "env":
            if arg not in os.environ:
                raise LaunchFileError(_where(scope, f"$(env {arg}): not set"))
            return os.environ[arg]
        raise LaunchFileError(_where(scope, f"substitution $({kind}) is not supported here"))

    return _SUBST.sub(one, text)


def _value(value, scope: _Scope):
    """A parameter value: substituted, then read as YAML (as launch_ros does)."""
    if isinstance(value, str):
        text = _subst(value, scope)
        try:
            return yaml.safe_load(text) if text != "" else ""
        except yaml.YAMLError:
            return text
    return value


def _join_ns(outer: str, inner: str) -> str:
    if inner.startswith("/"):
        return inner.rstrip("/") if inner != "/" else ""
    parts = [p for p in (outer.strip("/"), inner.strip("/")) if p]
    return "/" + "/".join(parts) if parts else ""


def _mapping(entity, kind: str, scope: _Scope, allowed: set[str]) -> dict:
    if not isinstance(entity, dict):
        raise LaunchFileError(_where(scope, f"{kind}: expected a mapping, got {type(entity).__name__}"))
    unknown = set(entity) - allowed
    if unknown:
        raise LaunchFileError(
            _where(scope, f"{kind}: {sorted(unknown)} not supported here (supported: {sorted(allowed)})"))
    return entity


def _condition(e: dict, kind: str, scope: _Scope) -> bool:
    """Whether an entity with optional `if` / `unless` keys is launched."""
    keep = True
    for key, want in (("if", True), ("unless", False)):
        if key in e:
            text = _subst(e[key], scope).strip().lower()
            if text not in ("true", "1", "false", "0"):
                raise LaunchFileError(_where(scope, f"{kind} {key}: expected true or false, got {text!r}"))
            keep = keep and ((text in ("true", "1")) == want)
    return keep


def _node(entity, scope: _Scope) -> NodeLaunch:
    e = _mapping(entity, "node", scope,
                 {"pkg", "exec", "name", "namespace", "param", "remap", "output", "if", "unless"})
    for key in ("pkg", "exec"):
        if key not in e:
            raise LaunchFileError(_where(scope, f"node: '{key}' is required"))
    params = dict(scope.set_params)
    files: list[str] = []
    for p in e.get("param", []) or []:
        p = _mapping(p, "node param", scope, {"name", "value", "from"})
        if "from" in p:
            path = _subst(p["from"], scope)
            if not Path(path).is_file():
                raise LaunchFileError(_where(scope, f"param from {path}: no such file"))
            files.append(path)
        elif "name" in p and "value" in p:
            params[_subst(p["name"], scope)] = _value(p["value"], scope)
        else:
            raise LaunchFileError(_where(scope, f"node param {p}: needs name and value, or from"))
    remaps = []
    for r in e.get("remap", []) or []:
        r = _mapping(r, "node remap", scope, {"from", "to"})
        remaps.append((_subst(r["from"], scope), _subst(r["to"], scope)))
    return NodeLaunch(
        package=_subst(e["pkg"], scope),
        executable=_subst(e["exec"], scope),
        name=_subst(e.get("name", ""), scope),
        namespace=_join_ns(scope.namespace, _subst(e.get("namespace", ""), scope)),
        params=params,
        param_files=tuple(files),
        remaps=tuple(remaps),
    )


def _entities(entities, scope: _Scope, out: list[NodeLaunch], depth: int) -> None:
    if not isinstance(entities, list):
        raise LaunchFileError(_where(scope, f"expected a list of entities, got {type(entities).__name__}"))
    for item in entities:
        if not isinstance(item, dict) or len(item) != 1:
            raise LaunchFileError(_where(scope, f"each entity is a one-key mapping, got {item!r}"))
        ((kind, body),) = item.items()
        if kind == "arg":
            a = _mapping(body, "arg", scope, {"name", "default", "description"})
            scope.declared.add(a["name"])
            if a["name"] not in scope.args:
                if "default" not in a:
                    raise LaunchFileError(_where(scope, f"argument '{a['name']}' has no default and was not given"))
                scope.args[a["name"]] = _subst(a["default"], scope)
        elif kind == "node":
            node = _node(body, scope)
            if _condition(body, "node", scope):
                out.append(node)
        elif kind == "group":
            inner = _Scope(scope.path, scope.args, scope.namespace, dict(scope.set_params), scope.declared)
            _entities(body, inner, out, depth)
        elif kind == "push_ros_namespace":
            scope.namespace = _join_ns(scope.namespace, _subst(_mapping(body, kind, scope, {"namespace"})["namespace"],
                                                              scope))
        elif kind == "set_parameter":
            p = _mapping(body, kind, scope, {"name", "value"})
            scope.set_params[_subst(p["name"], scope)] = _value(p["value"], scope)
        elif kind == "include":
            inc = _mapping(body, kind, scope, {"file", "arg", "if", "unless"})
            if not _condition(inc, kind, scope):
                continue
            path = Path(_subst(inc["file"], scope))
            if depth > 8:
                raise LaunchFileError(_where(scope, f"include {path}: nested more than 8 deep"))
            given = {}
            for a in inc.get("arg", []) or []:
                a = _mapping(a, "include arg", scope, {"name", "value"})
                given[a["name"]] = _subst(a["value"], scope)
            _file(path, given, scope.namespace, dict(scope.set_params), out, depth + 1)
        else:
            raise LaunchFileError(_where(scope, f"entity '{kind}' is not supported here"))


def _file(path: Path, args: dict[str, str], namespace: str, set_params: dict, out: list, depth: int) -> None:
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise LaunchFileError(f"{path}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise LaunchFileError(f"{path}: not YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict) or "launch" not in doc:
        raise LaunchFileError(f"{path}: expected a mapping with a 'launch' list")
    scope = _Scope(Path(path), dict(args), namespace, set_params)
    _entities(doc["launch"], scope, out, depth)
    unused = set(args) - scope.declared
    if unused:  # an include or the command line gave an argument the file never declares
        raise LaunchFileError(f"{path}: arguments {sorted(unused)} are not declared")


def load(path: str | os.PathLike, args: dict[str, str] | None = None) -> list[NodeLaunch]:
    """The nodes a launch file starts, in order, with `args` (name -> value) as `name:=value`."""
    out: list[NodeLaunch] = []
    _file(Path(path), {k: str(v) for k, v in (args or {}).items()}, "", {}, out, 0)
    return out


def parse_launch_arguments(items: list[str]) -> dict[str, str]:
    """['world:=flat', 'policy:=gail'] -> {'world': 'flat', 'policy': 'gail'}."""
    out = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise LaunchFileError(f"launch argument {item!r}: expected name:=value")
        out[name] = value
    return out
