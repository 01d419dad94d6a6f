"""Fixtures for system tests: start nodes as processes and stop them all, pass or fail."""

from __future__ import annotations

import pytest

from sim_bridge.processes import NodeProcess, wait_for  # noqa: F401  (wait_for re-exported)


@pytest.fixture
def start_node():
    started: list[NodeProcess] = []

    def _start(package: str, executable: str, **kwargs) -> NodeProcess:
        node = NodeProcess(package, executable, **kwargs)
        started.append(node)
        return node

    yield _start
    for node in reversed(started):
        node.stop()
        if node.proc.returncode not in (0, -2, 130, None):
            print(f"--- {node.name} exited {node.proc.returncode}; log:\n{node.output()[-3000:]}")
