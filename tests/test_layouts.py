"""The shipped RViz and Foxglove layouts name only topics the graph has, with the QoS it offers."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from gail_footstep.viz.foxglove_relay import RELAYED
from sim_bridge import topics as T

ROOT = Path(__file__).resolve().parents[1]


def _values(node, key):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == key:
                yield v
            yield from _values(v, key)
    elif isinstance(node, list):
        for v in node:
            yield from _values(v, key)


def test_the_rviz_layout_shows_graph_topics_with_their_qos():
    cfg = yaml.safe_load((ROOT / "ros2_ws/src/gail_footstep/rviz/gail_footstep.rviz").read_text())
    displays = cfg["Visualization Manager"]["Displays"]
    topics = {d["Name"]: d["Topic"] for d in displays if "Topic" in d}
    topics["RobotModel"] = next(d for d in displays if d["Name"] == "RobotModel")["Description Topic"]
    assert {t["Value"] for t in topics.values()} == {"/scan", "/elevation_map", "/footstep_markers",
                                                     "/robot_description"}
    for t in topics.values():
        graph = T.GRAPH[t["Value"]]
        expect = "Best Effort" if graph.sensor else "Reliable"
        assert t["Reliability Policy"] == expect, t
        assert t["Durability Policy"] == ("Transient Local" if graph.latched else "Volatile"), t
    assert cfg["Visualization Manager"]["Global Options"]["Fixed Frame"] == "odom"


def test_the_foxglove_layout_shows_relayed_channels():
    layout = json.loads((ROOT / "docs/foxglove_layout.json").read_text())
    relayed = {t.name for t in RELAYED}
    named = set(layout["configById"]["3D!robot"]["topics"]) | set(_values(layout, "topic"))
    named |= {re.match(r"(/[\w/]+)", p).group(1).rsplit(".", 1)[0] for p in _values(layout, "topicPath")}
    named |= {re.match(r"(/[\w/]+)", p["value"]).group(1) for p in layout["configById"]["Plot!base"]["paths"]}
    assert named and named <= relayed, named - relayed
