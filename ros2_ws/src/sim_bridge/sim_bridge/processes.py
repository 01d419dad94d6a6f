"""A small stand-in for `ros2 launch` (launch_ros has no wheels here): nodes as processes.

`NodeProcess` runs `ros2 run <pkg> <exe> --ros-args -p k:=v ...` (the workspace's stand-in or the
real ros2cli) in its own process group, its output in a log file; with a namespace, the node runs
under `__ns:=<namespace>` and remaps `/clock:=clock`, so that two graphs share a domain (every
graph topic is relative, sim_bridge.topics); `stop()` sends SIGINT to the
group, then SIGKILL after a grace period. The evaluation, recording and demo commands start their
ROS graphs with it, and the system tests through the `start_node` fixture (tests/conftest.py), which
stops every node it started even when the test fails.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import tempfile
import time


def param_override(key: str, value) -> str:
    """`key:=value` for -p: booleans as true/false, an empty string as '', inf and nan as YAML's .inf
    and .nan (rcl reads the value as YAML: `key:=` alone does not parse, `inf` is a string)."""
    if isinstance(value, bool):
        value = "true" if value else "false"
    elif value == "":
        value = "''"
    elif isinstance(value, float) and not math.isfinite(value):  # YAML's spelling, or rcl reads a string
        value = ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    return f"{key}:={value}"


class NodeProcess:
    def __init__(
        self,
        package: str,
        executable: str,
        params: dict | None = None,
        ros_args: list[str] | None = None,
        log_dir: str | None = None,
        namespace: str = "",
    ):
        args = ["ros2", "run", package, executable, "--ros-args"]
        if namespace:
            args += ["-r", f"__ns:={namespace}", "-r", "/clock:=clock"]
        args += list(ros_args or [])  # before the -p values: a later value wins over a --params-file
        for key, value in (params or {}).items():
            args += ["-p", param_override(key, value)]
        self.name = f"{package}/{executable}"
        self.log = tempfile.NamedTemporaryFile(prefix=f"{executable}_", suffix=".log", delete=False, dir=log_dir)
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def output(self) -> str:
        self.log.flush()
        with open(self.log.name, errors="replace") as f:
            return f.read()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, grace_s: float = 5.0) -> int | None:
        return stop_group(self.proc, grace_s)

    def __enter__(self) -> "NodeProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def stop_group(proc: subprocess.Popen, grace_s: float = 5.0) -> int | None:
    """End a process started with start_new_session=True and everything in its group: SIGINT, then
    SIGKILL after grace_s; returns its exit code."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=grace_s)
        except (subprocess.TimeoutExpired, ProcessLookupError):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=grace_s)
    return proc.returncode


def wait_for(predicate, timeout_s: float, period_s: float = 0.05) -> bool:
    """Poll `predicate()` until it is true or `timeout_s` of wall time passed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())
