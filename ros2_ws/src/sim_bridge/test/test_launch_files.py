"""sim_bridge.launch_files: the YAML launch subset, against hand-written files and their expected nodes."""

from __future__ import annotations

import pytest

from sim_bridge.launch_files import LaunchFileError, NodeLaunch, load, parse_launch_arguments

INNER = """launch:
  - arg: {name: rate, default: "5.0"}
  - node:
      pkg: elevation_map
      exec: elevation_mapping_node
      namespace: mapper
      param:
        - {name: publish_rate_hz, value: "$(var rate)"}
"""

OUTER = """launch:
  - arg: {name: world, default: "flat"}
  - arg: {name: sim_time, default: "true"}
  - node:
      pkg: sim_bridge
      exec: sim_node
      name: sim
      param:
        - {name: world, value: "$(var world)"}
        - {from: "$(dirname)/params.yaml"}
      remap:
        - {from: /joint_commands, to: cmd}
  - group:
      - push_ros_namespace: {namespace: robot_a}
      - set_parameter: {name: use_sim_time, value: "$(var sim_time)"}
      - include:
          file: "$(dirname)/inner.launch.yaml"
          arg:
            - {name: rate, value: "2.5"}
  - node: {pkg: gail_footstep, exec: swing_controller_node}
"""


@pytest.fixture
def files(tmp_path):
    (tmp_path / "inner.launch.yaml").write_text(INNER)
    (tmp_path / "outer.launch.yaml").write_text(OUTER)
    (tmp_path / "params.yaml").write_text("/**:\n  ros__parameters: {}\n")
    return tmp_path


def test_nodes_args_groups_and_includes_resolve_as_launch_does(files):
    nodes = load(files / "outer.launch.yaml", {"world": "stairs"})
    assert nodes == [
        NodeLaunch("sim_bridge", "sim_node", "sim", "", {"world": "stairs"}, (f"{files}/params.yaml",),
                   (("/joint_commands", "cmd"),)),
        # the group's namespace and parameter reach the included node; the value "true" reads as YAML
        NodeLaunch("elevation_map", "elevation_mapping_node", "", "/robot_a/mapper",
                   {"use_sim_time": True, "publish_rate_hz": 2.5}),
        # outside the group: neither
        NodeLaunch("gail_footstep", "swing_controller_node"),
    ]
    assert nodes[0].ros_args() == ["-r", "__node:=sim", "--params-file", f"{files}/params.yaml",
                                   "-r", "/joint_commands:=cmd"]
    assert nodes[1].ros_args() == ["-r", "__ns:=/robot_a/mapper"]


def test_defaults_apply_without_arguments(files):
    nodes = load(files / "outer.launch.yaml")
    assert nodes[0].params == {"world": "flat"} and nodes[1].params["publish_rate_hz"] == 2.5


@pytest.mark.parametrize("text, needle", [
    ("launch:\n  - executable: {cmd: ls}\n", "entity 'executable' is not supported"),
    ("launch:\n  - node: {pkg: a, exec: b, respawn: true}\n", "['respawn'] not supported"),
    ("launch:\n  - node: {pkg: a}\n", "'exec' is required"),
    ("launch:\n  - node: {pkg: a, exec: b, param: [{name: x, value: '$(var nope)'}]}\n",
     "$(var nope): no such argument"),
    ("launch:\n  - node: {pkg: a, exec: '$(command ls)'}\n", "$(command) is not supported"),
    ("launch:\n  - arg: {name: x}\n", "argument 'x' has no default"),
    ("nodes: []\n", "expected a mapping with a 'launch' list"),
    ("launch: [unclosed\n", "not YAML"),
    ("launch:\n  - node: {pkg: a, exec: b, param: [{from: /no/such/params.yaml}]}\n", "no such file"),
])
def test_a_file_outside_the_subset_is_one_error_naming_the_file(tmp_path, text, needle):
    path = tmp_path / "bad.launch.yaml"
    path.write_text(text)
    with pytest.raises(LaunchFileError) as err:
        load(path)
    assert str(err.value).startswith(str(path)) and needle in str(err.value), str(err.value)


def test_if_and_unless_keep_or_skip_a_node_or_an_include(files):
    (files / "cond.launch.yaml").write_text("""launch:
  - arg: {name: expert, default: "false"}
  - node: {pkg: gail_footstep, exec: expert_planner_node, if: "$(var expert)"}
  - node: {pkg: gail_footstep, exec: footstep_policy_node, unless: "$(var expert)"}
  - include: {file: "$(dirname)/inner.launch.yaml", if: "$(var expert)"}
""")
    assert [n.executable for n in load(files / "cond.launch.yaml")] == ["footstep_policy_node"]
    assert [n.executable for n in load(files / "cond.launch.yaml", {"expert": "1"})] == [
        "expert_planner_node", "elevation_mapping_node"]
    with pytest.raises(LaunchFileError, match="node if: expected true or false, got 'yes'"):
        load(files / "cond.launch.yaml", {"expert": "yes"})


def test_an_undeclared_argument_is_refused(files):
    with pytest.raises(LaunchFileError, match=r"arguments \['wrold'\] are not declared"):
        load(files / "outer.launch.yaml", {"wrold": "typo"})
    assert parse_launch_arguments(["a:=1", "b:="]) == {"a": "1", "b": ""}
    with pytest.raises(LaunchFileError, match="expected name:=value"):
        parse_launch_arguments(["world=up"])


def test_parameter_overrides_spell_values_as_rcl_reads_them():
    from sim_bridge.processes import param_override

    assert [param_override("a", v) for v in (True, "", float("inf"), -float("inf"), 0.5, "x")] == [
        "a:=true", "a:=''", "a:=.inf", "a:=-.inf", "a:=0.5", "a:=x"]
