"""The replay video: frames follow the recorded base pose."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np

from gail_footstep.viz.replay import VideoConfig, render_episode_gif
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.worlds.spec import load_suite, resolve_suite_path


def test_gif_has_one_frame_per_period_and_the_robot_moves(tmp_path):
    world = load_suite(resolve_suite_path("smoke")).worlds[0]
    t = np.array([0.0, 1.0, 2.0])
    p = np.array([[0.6, 0.0, 0.5], [0.8, 0.0, 0.5], [1.0, 0.0, 0.6]])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    q = np.tile(ANYMAL_B.nominal_joint_positions(), (3, 1))
    out = tmp_path / "ep.gif"
    n = render_episode_gif(
        world, t, p, quat, t, q, out, VideoConfig(frame_period_s=1.0, width_px=64, height_px=48), progress=False
    )
    assert n == 3
    frames = imageio.mimread(out)
    assert len(frames) == 3 and frames[0].shape[:2] == (48, 64)
    # The chase camera follows the base, so the terrain shifts in the picture as the robot moves
    # (a GIF writer would merge identical frames, so three frames also means three views).
    f = [np.asarray(fr, dtype=float)[..., :3] for fr in frames]
    assert np.abs(f[0] - f[1]).mean() > 0.5 and np.abs(f[1] - f[2]).mean() > 0.5
