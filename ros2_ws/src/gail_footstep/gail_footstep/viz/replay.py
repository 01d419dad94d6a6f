"""A headless video of a recorded episode, replayed from its bag (core, no rclpy).

The simulator that ran the episode lives in another process (sim_node), so the video is made
afterwards from what the bag recorded: for each frame, the base pose from /odom and the 12 joint
angles from /joint_states at that sim time are put on the same robot model in a fresh PyBullet
world (no physics stepping), and PyBullet's software renderer (TinyRenderer, no display or GPU)
draws a chase-camera frame. Frames are taken every `frame_period_s` of sim time and played at
`fps`, so the clip runs frame_period_s * fps times faster than real time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from tqdm import tqdm

from sim_bridge.physics.simulator import SimConfig, Simulator
from sim_bridge.worlds.spec import WorldSpec


@dataclass(frozen=True)
class VideoConfig:
    frame_period_s: float = 1.0
    """Sim time between two frames [s]."""
    fps: float = 10.0
    """Playback frames per second of the GIF [1/s]."""
    width_px: int = 320
    height_px: int = 240
    max_frames: int = 400
    """At most this many frames (evenly spread over the episode)."""

    def __post_init__(self) -> None:
        if self.frame_period_s <= 0 or self.fps <= 0:
            raise ValueError("frame_period_s and fps must be > 0")
        if self.width_px < 16 or self.height_px < 16 or self.max_frames < 1:
            raise ValueError("width_px, height_px >= 16 and max_frames >= 1 required")


def _at(t_samples: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """The latest sample at or before t (the first one before the stream starts)."""
    i = int(np.searchsorted(t_samples, t, side="right")) - 1
    return values[max(i, 0)]


def render_episode_gif(
    world: WorldSpec,
    t_odom: np.ndarray,
    p_odom_base: np.ndarray,
    q_odom_base: np.ndarray,
    t_joints: np.ndarray,
    q_joints: np.ndarray,
    out_path: str | Path,
    config: VideoConfig = VideoConfig(),
    progress: bool = True,
) -> int:
    """Write a GIF of the episode to out_path; returns the number of frames."""
    if len(t_odom) == 0 or len(t_joints) == 0:
        raise ValueError(f"{out_path}: no /odom or /joint_states samples to replay")
    t0, t1 = max(t_odom[0], t_joints[0]), min(t_odom[-1], t_joints[-1])
    times = np.arange(t0, t1 + 1e-9, config.frame_period_s)
    if len(times) > config.max_frames:
        times = np.linspace(t0, t1, config.max_frames)
    frames = []
    with Simulator(world, SimConfig(laser_enabled=False, settle_time_s=0.0)) as sim:
        for t in tqdm(times, desc="video", unit="frame", disable=not progress, leave=False):
            sim.set_robot_state(_at(t_odom, p_odom_base, t), _at(t_odom, q_odom_base, t), _at(t_joints, q_joints, t))
            frames.append(sim.render_rgb(config.width_px, config.height_px))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(out_path, frames, duration=1.0 / config.fps, loop=0)
    return len(frames)
