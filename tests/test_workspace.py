"""The workspace as a new user meets it: packages, entry points, the `ros2 run` stand-in."""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sim_bridge", "elevation_map", "gail_footstep")


def _clean_shell(cmd: str, extra_path: str | None = None) -> subprocess.CompletedProcess:
    """Run `cmd` in a login-free bash that has only sourced the workspace (no venv activation)."""
    env = {k: os.environ[k] for k in ("HOME", "ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE") if k in os.environ}
    env["PATH"] = "/usr/bin:/bin" + (f":{extra_path}" if extra_path else "")
    script = f"cd {ROOT} && source ros2_ws/install/setup.bash && {cmd}"
    return subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("package", PACKAGES)
def test_package_manifest_is_format_3_ament_python(package):
    root = ET.parse(ROOT / "ros2_ws/src" / package / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.find("export/build_type").text == "ament_python"
    assert "rclpy" in [d.text for d in root.findall("exec_depend")]
    assert (ROOT / "ros2_ws/src" / package / "resource" / package).exists()


def test_sourcing_the_workspace_alone_gives_the_cli_and_the_executables():
    res = _clean_shell("gail-footstep --help && ros2 pkg executables")
    assert res.returncode == 0, res.stderr
    assert "bench" in res.stdout
    for line in ("sim_bridge sim_node", "elevation_map elevation_mapping_node"):
        assert line in res.stdout


def test_ros2_run_resolves_from_the_ament_index_and_reports_unknown_executables():
    res = _clean_shell("ros2 run sim_bridge no_such_node")
    assert res.returncode == 1
    assert "No executable found" in res.stderr
    res = _clean_shell("ros2 run no_such_package x")
    assert res.returncode == 1 and "Package not found" in res.stderr
    res = _clean_shell("ros2 run gail_footstep gail-footstep --help")
    assert res.returncode == 0 and "COMMAND" in res.stdout


def test_ros2_standin_never_shadows_a_real_ros2(tmp_path):
    fake = tmp_path / "ros2"
    fake.write_text("#!/bin/sh\necho real-ros2 \"$@\"\n")
    fake.chmod(0o755)
    res = _clean_shell("ros2 run sim_bridge sim_node", extra_path=str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "real-ros2 run sim_bridge sim_node"


def test_params_lists_every_node_with_documented_defaults():
    res = _clean_shell("gail-footstep params")
    assert res.returncode == 0, res.stderr
    blocks = [b for b in res.stdout.split("\n\n") if b.strip() and not b.startswith("pybullet")]
    nodes = {b.strip().splitlines()[0].split()[-1] for b in blocks if not b.startswith(" ")}
    assert {"sim_node", "elevation_mapping_node", "demo_recorder"} <= nodes
    assert "real_time_factor" in res.stdout and "time_step_s                  0.0025" in res.stdout
    # Every parameter line carries a meaning (the config field's docstring).
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("  ")]
    assert lines and all(len(ln.split(None, 2)) == 3 for ln in lines)


def test_parameter_docs_are_current():
    """docs/PARAMETERS.md is what `make docs` generates from the code today."""
    res = _clean_shell("tools/make_parameter_docs.sh")
    assert res.returncode == 0, res.stderr
    assert (ROOT / "docs/PARAMETERS.md").read_text() == res.stdout, "docs/PARAMETERS.md is stale: run `make docs`"
