"""Session-wide test isolation: every pytest process gets its own ROS 2 domain, localhost only.

ROS_DOMAIN_ID is derived from the pytest-xdist worker id (gw0, gw1, ...) and the process id, so two
test runs on one machine (or two workers of one run) never share a domain; IDs stay in 1..101
(shared/reference/ros2_wheels.md: higher IDs overflow Fast DDS's port range). Child processes (the
nodes that system tests start) inherit the environment.
"""

from __future__ import annotations

import os

_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_worker_index = int("".join(ch for ch in _worker if ch.isdigit()) or 0)
os.environ["ROS_DOMAIN_ID"] = str(1 + (os.getpid() * 7 + _worker_index) % 101)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("PYTHONUNBUFFERED", "1")
