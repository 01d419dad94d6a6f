"""tf2_msgs/msg/TFMessage on the pip-wheel path: the workspace's tf2_msgs package (upstream's
definition, built by `make setup`) has upstream's type hash, crosses between processes over Fast DDS,
and tools/fix_rosidl_cmake_paths.py, which makes the build possible, rewrites only what it must."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest
import rclpy
from ament_index_python.packages import get_package_share_directory
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_typestore
from tf2_msgs.msg import TFMessage

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "fix_rosidl_cmake_paths.py"
PUBLISHER = Path(__file__).parent / "helpers" / "tf_publisher.py"
TS = get_typestore(Stores.ROS2_JAZZY)
PY = f"python{sys.version_info.major}.{sys.version_info.minor}"

TRANSFORMS = [
    {"stamp": [1_700_000_000, 123_456_789], "frame_id": "odom", "child_frame_id": "base",
     "translation": [1.25, -0.5, 0.55], "rotation": [0.0, 0.0, 0.3826834323650898, 0.9238795325112867]},
    {"stamp": [1_700_000_001, 5], "frame_id": "base", "child_frame_id": "LF_FOOT",
     "translation": [0.3, 0.2, -0.45], "rotation": [0.1, -0.2, 0.3, 0.9273618495495703]},
]


def _values(msg) -> list[dict]:
    """The TRANSFORMS-shaped values of a TFMessage, from rclpy's or rosbags' message classes."""
    out = []
    for t in msg.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append({"stamp": [t.header.stamp.sec, t.header.stamp.nanosec], "frame_id": t.header.frame_id,
                    "child_frame_id": t.child_frame_id, "translation": [tr.x, tr.y, tr.z],
                    "rotation": [r.x, r.y, r.z, r.w]})
    return out


# --- the built type -------------------------------------------------------------------------------

def test_the_workspace_package_holds_upstreams_definition():
    msg = ROOT / "ros2_ws/src/tf2_msgs/msg/TFMessage.msg"
    assert msg.read_text() == "geometry_msgs/TransformStamped[] transforms\n"


@pytest.mark.parametrize("name", ["TFMessage", "TF2Error"])
def test_type_hash_of_the_built_type_equals_rosbags_jazzy_hash(name):
    """rosidl writes the RIHS01 hash into share/tf2_msgs/msg/<name>.json; rosbags computes it from
    its own copy of the Jazzy definitions. Equal hashes mean the same type to every Jazzy peer."""
    description = Path(get_package_share_directory("tf2_msgs")) / "msg" / f"{name}.json"
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(description.read_text())["type_hashes"]}
    built = hashes[f"tf2_msgs/msg/{name}"]
    expected = TS.hash_rihs01(f"tf2_msgs/msg/{name}")
    assert built.startswith("RIHS01_") and len(built) == 7 + 64
    assert built == expected


# --- two processes --------------------------------------------------------------------------------

@pytest.mark.system
def test_a_tfmessage_with_two_transforms_crosses_between_processes():
    """A helper process publishes; this process subscribes twice: as rclpy messages, and as raw CDR
    bytes decoded by rosbags (so the wire layout is upstream's too). The publisher's endpoint
    advertises the type hash rosbags computes."""
    topic = "/tf_test"
    rclpy.init()
    try:
        node = rclpy.create_node("tf_subscriber")
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        got, raw = [], []
        node.create_subscription(TFMessage, topic, got.append, qos)
        node.create_subscription(TFMessage, topic, raw.append, qos, raw=True)
        pub = subprocess.Popen([sys.executable, str(PUBLISHER), topic, json.dumps(TRANSFORMS)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            # The publisher's endpoint is read while it lives (it exits once acked): the graph
            # keeps no endpoint of a process that is gone.
            deadline = time.monotonic() + 20.0
            infos = []
            while not (got and raw and infos) and time.monotonic() < deadline and pub.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.05)
                infos = node.get_publishers_info_by_topic(topic) or infos
            out, _ = pub.communicate(timeout=20)
        finally:
            if pub.poll() is None:
                pub.kill()
                pub.wait()
        assert pub.returncode == 0, out
        assert json.loads(out.strip().splitlines()[-1]) == {"acked": 1}, out
        assert len(got) == 1 and len(raw) == 1
        assert _values(got[0]) == TRANSFORMS
        assert _values(TS.deserialize_cdr(bytes(raw[0]), "tf2_msgs/msg/TFMessage")) == TRANSFORMS
        hashes = {str(i.topic_type_hash) for i in infos}
        assert hashes == {TS.hash_rihs01("tf2_msgs/msg/TFMessage")}, hashes
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


# --- tools/fix_rosidl_cmake_paths.py --------------------------------------------------------------

FOREIGN = "/opt/python/cp311-cp311"
EXPORT = """# Generated by CMake
add_library(foo_msgs::foo_msgs__rosidl_generator_py SHARED IMPORTED)

set_target_properties(foo_msgs::foo_msgs__rosidl_generator_py PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES "{dirs}"
)
"""


def _tool(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True, timeout=30)


def _fake_venv(root: Path, dirs: str, name: str = "foo_msgs") -> Path:
    """A virtual environment with NumPy's include directory and one wheel export file naming `dirs`."""
    (root / "pyvenv.cfg").write_text("home = /usr/bin\n")
    (root / "lib" / PY / "site-packages/numpy/_core/include").mkdir(parents=True)
    cmake = root / "share" / name / "cmake" / f"export_{name}__rosidl_generator_pyExport.cmake"
    cmake.parent.mkdir(parents=True)
    cmake.write_text(EXPORT.format(dirs=dirs))
    return cmake


def test_fix_tool_rewrites_the_build_machines_paths_to_the_venv_and_then_changes_nothing(tmp_path):
    venv = tmp_path / "venv"
    venv.mkdir()
    foreign = f"{FOREIGN}/include/{PY};{FOREIGN}/lib/{PY}/site-packages/numpy/_core/include"
    cmake = _fake_venv(venv, foreign + ";${_IMPORT_PREFIX}/include/foo_msgs;/usr")
    first = _tool("--prefix", str(venv))
    assert first.returncode == 0, first.stderr
    py_include = sysconfig.get_paths()["include"]
    local_numpy = venv / "lib" / PY / "site-packages/numpy/_core/include"
    fixed = f"{py_include};{local_numpy};${{_IMPORT_PREFIX}}/include/foo_msgs;/usr"
    assert cmake.read_text() == EXPORT.format(dirs=fixed)
    assert f"rewrote share/foo_msgs/cmake/{cmake.name}" in first.stdout
    assert f"{FOREIGN}/include/{PY} -> {py_include}" in first.stdout
    before = (cmake.read_bytes(), cmake.stat().st_mtime_ns)
    second = _tool("--prefix", str(venv))
    assert second.returncode == 0, second.stderr
    assert second.stdout == "" and second.stderr == ""
    assert (cmake.read_bytes(), cmake.stat().st_mtime_ns) == before


def test_fix_tool_never_writes_through_a_link_out_of_the_venv(tmp_path):
    venv = tmp_path / "venv"
    venv.mkdir()
    _fake_venv(venv, "/usr")
    outside = tmp_path / "outside.cmake"
    text = EXPORT.format(dirs=f"{FOREIGN}/include/{PY}")
    outside.write_text(text)
    (venv / "share/bar_msgs/cmake").mkdir(parents=True)
    (venv / "share/bar_msgs/cmake/export_bar_msgs__rosidl_generator_pyExport.cmake").symlink_to(outside)
    res = _tool("--prefix", str(venv))
    assert res.returncode == 0, res.stderr
    assert outside.read_text() == text and res.stdout == ""


@pytest.mark.parametrize("dirs, problem", [
    ("/build/machine/only/include", "does not exist and is no Python or site-packages path"),
    (f"{FOREIGN}/include/python2.7", f"is for python2.7, this interpreter is {PY}"),
    (f"{FOREIGN}/lib/{PY}/site-packages/nosuchpkg/include", "does not exist and neither does"),
])
def test_fix_tool_refuses_a_path_it_cannot_map_with_one_line_naming_the_file(tmp_path, dirs, problem):
    cmake = _fake_venv(tmp_path, dirs)
    res = _tool("--prefix", str(tmp_path))
    assert res.returncode == 1
    assert res.stdout == "" and len(res.stderr.splitlines()) == 1, res.stderr
    assert str(cmake) in res.stderr and problem in res.stderr and dirs in res.stderr
    assert cmake.read_text() == EXPORT.format(dirs=dirs)


def test_fix_tool_edits_nothing_but_a_virtual_environment(tmp_path):
    res = _tool("--prefix", str(tmp_path))
    assert res.returncode == 1
    assert res.stderr.strip() == (f"fix_rosidl_cmake_paths: {tmp_path.resolve()}: not a virtual environment "
                                  "(no pyvenv.cfg); the tool edits only a venv")


def test_the_venvs_wheels_are_already_fixed_by_make_setup():
    res = _tool()
    assert res.returncode == 0 and res.stdout == "" and res.stderr == "", res.stdout + res.stderr


# --- the Makefile ---------------------------------------------------------------------------------

@pytest.mark.parametrize("wheels", ["1", "0"])
def test_make_builds_tf2_msgs_only_on_the_pip_path(wheels):
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAKE")}
    res = subprocess.run(["make", "-n", "build", f"ROS_WHEELS={wheels}"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=30)
    assert res.returncode == 0, res.stderr
    assert ("--packages-skip tf2_msgs" in res.stdout) == (wheels == "0")
    assert ("tools/fix_rosidl_cmake_paths.py" in res.stdout) == (wheels == "1")
