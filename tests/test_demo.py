"""`gail-footstep demo` end to end on a short episode: the graph runs and every output is written."""

from __future__ import annotations

import json
import os
import re
import subprocess

import imageio.v2 as imageio
import pytest

pytestmark = pytest.mark.system


def test_demo_writes_bag_json_plots_and_video(tmp_path):
    out = tmp_path / "demo"
    res = subprocess.run(
        ["gail-footstep", "demo", "--out", str(out), "--suite", "smoke", "--max-sim-time", "12", "--frame-period", "2"],
        capture_output=True, text=True, timeout=300, env=os.environ.copy(),
    )
    # 12 s of sim time is not enough to traverse: exit code 1 says so, and everything is written.
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    evaluation = json.loads((out / "evaluation.json").read_text())
    # The default planner is the shipped GAIL policy; the expert's record on the same world (in
    # process, for the footstep plot's reference footholds) rides along.
    assert evaluation["via"] == "ros" and evaluation["policy"] == "gail"
    (world,) = evaluation["worlds"]
    assert world["traversed"] is False and world["touchdowns"] >= 1
    assert evaluation["expert_inproc"]["name"] == world["name"] and evaluation["expert_inproc"]["touchdowns"] >= 1
    assert 11.0 <= world["sim_time_s"] <= 14.0
    assert set(evaluation["summary"]) >= {"worlds", "traversed_rate", "fall_rate", "edge_distance_p01_m"}
    assert (out / "bag" / "metadata.yaml").exists()
    # sim_node's start gate waited for the recorder: the bag begins at the first step (/clock at
    # one clock period, 5 ms), with no gate time-out.
    from gail_footstep.commands.record import first_clock_s

    assert first_clock_s(out / "bag") == pytest.approx(0.005, abs=1e-9)
    [sim_log] = (out / "logs").glob("sim_node_*.log")
    assert "starting anyway" not in sim_log.read_text()
    for png in ("footsteps.png", "elevation_map.png"):
        assert (out / png).stat().st_size > 5000
    # 12 s at one frame per 2 s of sim time: at least 5 renders. The GIF writer (Pillow) merges
    # identical consecutive frames (the robot standing still between two renders), so the file
    # may hold fewer: at least two different ones.
    rendered = re.search(r"climb\.gif \((\d+) frames\)", res.stdout)
    assert rendered and int(rendered.group(1)) >= 5, res.stdout[-2000:]
    frames = imageio.mimread(out / "climb.gif")
    assert 2 <= len(frames) <= int(rendered.group(1))
    assert "[demo] wrote" in res.stdout
