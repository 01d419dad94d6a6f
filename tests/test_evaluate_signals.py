"""`gail-footstep evaluate --via ros` stopped by SIGINT (Ctrl-C) or SIGTERM stops its node
processes too (they run in their own sessions, so neither signal reaches them from a terminal)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system


def _children(pid: int) -> list[int]:
    """PIDs whose parent is `pid` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_evaluate_and_its_nodes(sig, tmp_path):
    proc = subprocess.Popen(
        [
            "gail-footstep",
            "evaluate",
            "--suite",
            "smoke",
            "--policy",
            "expert",
            "--via",
            "ros",
            "--json",
            str(tmp_path / "e.json"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=os.environ.copy(),
    )
    nodes: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(nodes) < 4:  # mapper, controller, planner, sim_node
            time.sleep(0.5)
            assert proc.poll() is None, proc.stdout.read()[-3000:]
            nodes = _children(proc.pid)
        assert len(nodes) >= 4, f"the graph did not come up: children {nodes}"
        time.sleep(2.0)
        proc.send_signal(sig)
        proc.wait(timeout=60)
        assert proc.returncode != 0
        t_end = time.monotonic() + 10
        while time.monotonic() < t_end and any(_alive(p) for p in nodes):
            time.sleep(0.2)
        assert not any(_alive(p) for p in nodes), (
            f"node processes left after {sig.name}: {[p for p in nodes if _alive(p)]}"
        )
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p in nodes:
            if _alive(p):
                os.killpg(p, signal.SIGKILL)
