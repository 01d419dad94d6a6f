"""A small stand-in for `ros2 launch` (launch_ros has no wheels here): nodes as processes.

`NodeProcess` runs `ros2 run <pkg> <exe> --ros-args -p k:=v ...` (the workspace's stand-in or the
real ros2cli) in its own process group, its output in a log file; `stop()` sends SIGINT to the
group, then SIGKILL after a grace period. The evaluation, recording and demo commands start their
ROS graphs with it, and the system tests through the `start_node` fixture (tests/conftest.py), which
stops every node it started even when the test fails.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time


class NodeProcess:
    def __init__(
        self,
        package: str,
        executable: str,
        params: dict | None = None,
        ros_args: list[str] | None = None,
        log_dir: str | None = None,
    ):
        args = ["ros2", "run", package, executable, "--ros-args"]
        for key, value in (params or {}).items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            args += ["-p", f"{key}:={value}"]
        args += list(ros_args or [])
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
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=grace_s)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(timeout=grace_s)
        return self.proc.returncode

    def __enter__(self) -> "NodeProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def wait_for(predicate, timeout_s: float, period_s: float = 0.05) -> bool:
    """Poll `predicate()` until it is true or `timeout_s` of wall time passed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())
