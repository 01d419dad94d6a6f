"""Joint-mode demonstration pairs (issue 7): bags -> arrays -> DemoSet.

joint_demo_arrays(bag) = data.extract.joint_pairs (every 0.1 s: joints (N, 4, 12) = q at t-0.3,
t-0.2, t-0.1, t oldest first, action (N, 12) = q(t+0.1) - q(t), maps deduplicated with map_index)
plus base_pose (N, 7): the latest /odom at or before t (the policy view is centred on the base and
its heights are relative to the base z; the dataset's joint mode does not store the pose).

load_joint_demos(npz) -> DemoSet with obs {"map": policy_view (N, 2, n_x, n_y), "feet": the joint
stack (N, 48)} and actions (N, 12) [rad]. Also reads a "view" npz (view_map, view_feet, action,
episode) as storage.demos.load_demos does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from gail_footstep.learning.observation import ViewConfig, policy_view
from gail_footstep.learning.storage.demos import DemoSet, load_demos

_NO_FEET = np.zeros(8)


def joint_demo_arrays(bag_path: str | Path, config=None) -> dict:
    """The joint-mode arrays of one bag plus base_pose (module doc); ValueError without /odom."""
    from gail_footstep.data.bagread import read_bag
    from gail_footstep.data.extract import ExtractConfig, _at_or_before, joint_pairs
    from gail_footstep.learning.joint_space import CONTACT_THRESHOLD_N

    bag = read_bag(bag_path, "footstep")  # the joint mode's topics plus /odom
    if len(bag.t_odom) == 0:
        raise ValueError(f"{bag_path}: joint mode needs /odom (the policy view is centred on the base)")
    a = joint_pairs(bag, config or ExtractConfig())
    io = _at_or_before(bag.t_odom, a["t_s"])
    keep = io >= 0
    out = {k: (v[keep] if k in ("joints", "action", "t_s", "map_index") else v) for k, v in a.items()
           if not k.startswith("_")}
    io = io[keep]
    out["base_pose"] = np.concatenate([bag.p_odom_base[io], bag.q_odom_base[io]], axis=1).astype(np.float32)
    # The better stack's extras at the frame times t - 0.3 .. t: contact flags and base roll, pitch.
    h, period = (config or ExtractConfig()).history, (config or ExtractConfig()).period_s
    times = out["t_s"][:, None] + period * np.arange(-(h - 1), 1)[None, :]  # (N, h)
    extras = np.zeros((*times.shape, 6), dtype=np.float32)
    for leg in range(4):
        ic = _at_or_before(bag.t_contact[leg], times)
        f = (
            np.where(ic >= 0, bag.f_contact[leg][np.clip(ic, 0, None)], 0.0)
            if len(bag.t_contact[leg])
            else np.zeros(times.shape)
        )
        extras[..., leg] = f >= CONTACT_THRESHOLD_N
    iq = np.clip(_at_or_before(bag.t_odom, times), 0, None)
    extras[..., 4:6] = matrix_to_rpy_batch(bag.q_odom_base[iq])[..., :2]
    out["extras"] = extras
    return out


def matrix_to_rpy_batch(q_xyzw: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw -> (..., 3) roll, pitch, yaw via sim_bridge.robot.transforms."""
    from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix

    flat = np.asarray(q_xyzw, dtype=float).reshape(-1, 4)
    rpy = np.array([matrix_to_rpy(quat_to_matrix(q)) for q in flat])
    return rpy.reshape(*np.shape(q_xyzw)[:-1], 3)


def concat_episodes(parts: list[dict]) -> dict:
    """One array set from per-bag arrays: map_index offset into the stacked maps, episode = bag index."""
    keys = ("joints", "action", "base_pose", "map_elevation", "map_centre_xy") + (
        ("extras",) if all("extras" in a for a in parts) else ()
    )
    out = {k: [] for k in keys + ("map_index", "episode")}
    m_off = 0
    for i, a in enumerate(parts):
        for k in keys:
            out[k].append(a[k])
        out["map_index"].append(a["map_index"] + m_off)
        out["episode"].append(np.full(len(a["action"]), i, dtype=np.int64))
        m_off += len(a["map_elevation"])
    return {k: np.concatenate(v) for k, v in out.items()}


def view_arrays(arrays: dict, view: ViewConfig = ViewConfig(), stack: str = "q") -> dict:
    """{"view_map" (N, 2, n_x, n_y), "view_feet" (N, 48 or 72), "action", "episode"} from joint
    arrays (stack 'q+contact+attitude' needs "extras" (N, 4, 6))."""
    joints = np.asarray(arrays["joints"], dtype=np.float32)
    if stack != "q":
        if "extras" not in arrays:
            raise ValueError(f"stack {stack!r}: the arrays have no 'extras' (contact flags, roll, pitch)")
        joints = np.concatenate([joints, np.asarray(arrays["extras"], dtype=np.float32)], axis=2)
    N = joints.shape[0]
    maps = np.zeros((N, *view.map_shape), dtype=np.float32)
    for i in range(N):
        m = int(arrays["map_index"][i])
        maps[i] = policy_view(arrays["map_elevation"][m], arrays["map_centre_xy"][m], arrays["base_pose"][i][:3],
                              _NO_FEET, view)["map"]
    episode = np.asarray(arrays["episode"]) if "episode" in arrays else np.zeros(N, dtype=np.int64)
    return {"view_map": maps, "view_feet": joints.reshape(N, -1), "action": np.asarray(arrays["action"], np.float32),
            "episode": episode}


def load_joint_demos(path: str, view: ViewConfig = ViewConfig(), stack: str = "q") -> DemoSet:
    """A joint-mode DemoSet from a view npz or a joint array npz (needs base_pose); ValueError
    naming a missing array or a view npz whose stack width does not match."""
    with np.load(path) as z:
        keys = set(z.files)
        if {"view_feet", "view_map", "action"} <= keys:
            pass
        else:
            for k in ("joints", "action", "base_pose", "map_index", "map_elevation", "map_centre_xy"):
                if k not in keys:
                    raise ValueError(f"{path}: missing array {k!r} for joint mode (has {sorted(keys)})")
            v = view_arrays({k: z[k] for k in z.files}, view, stack)
            return _to_demos(v)
        width = z["view_feet"].shape[1]
    from gail_footstep.learning.joint_space import JointModeConfig

    want = JointModeConfig(stack=stack).state_dim
    if width != want:
        raise ValueError(f"{path}: view_feet has {width} columns, stack {stack!r} needs {want}")
    return load_demos(path, view)


def _to_demos(v: dict) -> DemoSet:
    obs = {"map": torch.as_tensor(v["view_map"]), "feet": torch.as_tensor(v["view_feet"])}
    actions = torch.as_tensor(v["action"], dtype=torch.float32)
    finite = torch.isfinite(actions).all(dim=1) & torch.isfinite(obs["feet"]).all(dim=1)
    keep = finite.numpy()
    return DemoSet({k: t[finite] for k, t in obs.items()}, actions[finite], np.asarray(v["episode"])[keep])
