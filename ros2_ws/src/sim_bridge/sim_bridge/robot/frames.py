"""The robot's TF tree as transforms: what sim_node broadcasts on /tf and /tf_static.

The tree is the URDF's (sim_bridge.robot.urdf), with the odometry frame on top:

    odom --(floating base, /tf)--> base --<LEG>_HAA--> <LEG>_HIP --<LEG>_HFE--> <LEG>_THIGH
         --<LEG>_KFE--> <LEG>_SHANK --(fixed)--> <LEG>_FOOT;  base --(fixed)--> laser

Every joint origin carries no rotation (urdf module docstring), so a revolute joint with angle q
about the unit axis a, whose origin is the vector v of model.leg_vectors, gives

    T_parent_child(q) = [ R_a(q)  v ]
                        [ 0       1 ]

(HAA: a = x, HFE and KFE: a = y). The fixed joints are the foot-sphere centre (shank -> foot, the
fourth leg vector) and the laser mount (model.T_base_laser()). Like robot_state_publisher, the
movable joints go on /tf at the state rate and the fixed ones once on the latched /tf_static.
Pure numpy: sim_bridge.conversions turns FrameTransforms into geometry_msgs/TransformStamped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES, JOINT_TYPES, LEG_NAMES, RobotModel
from sim_bridge.robot.transforms import make_T, matrix_to_quat, quat_to_matrix

ODOM_FRAME = "odom"
BASE_FRAME = "base"
LASER_FRAME = "laser"


@dataclass(frozen=True)
class FrameTransform:
    """One edge of the tree: the child frame's pose in the parent frame."""

    parent: str
    child: str
    translation_m: tuple[float, float, float]
    """Child origin in the parent frame [m]."""
    rotation_xyzw: tuple[float, float, float, float]
    """R_parent_child as a unit quaternion x, y, z, w."""

    def matrix(self) -> np.ndarray:
        """T_parent_child, 4 x 4."""
        return make_T(np.asarray(self.translation_m), quat_to_matrix(np.asarray(self.rotation_xyzw)))


def _edge(parent: str, child: str, p: np.ndarray, R: np.ndarray) -> FrameTransform:
    q = matrix_to_quat(np.asarray(R, dtype=float))
    return FrameTransform(parent, child, tuple(float(x) for x in p), tuple(float(x) for x in q))


_PARENT_CHILD = (("base", "HIP"), ("HIP", "THIGH"), ("THIGH", "SHANK"))
"""Per joint type HAA, HFE, KFE: the parent and child link suffixes ("base" is the base link)."""
_AXIS_INDEX = np.array([{"HAA": 0, "HFE": 1, "KFE": 1}[t] for t in JOINT_TYPES] * len(LEG_NAMES))
"""Per joint in JOINT_NAMES order: its axis, 0 = x (HAA), 1 = y (HFE, KFE)."""


def joint_quaternions(q: np.ndarray) -> np.ndarray:
    """R_parent_child of each joint as x, y, z, w, shape (12, 4): a rotation by q about the unit
    axis a is (a sin(q/2), cos(q/2))."""
    q = np.asarray(q, dtype=float).reshape(len(JOINT_NAMES))
    quats = np.zeros((len(JOINT_NAMES), 4))
    quats[np.arange(len(JOINT_NAMES)), _AXIS_INDEX] = np.sin(0.5 * q)
    quats[:, 3] = np.cos(0.5 * q)
    return quats


def joint_edges(model: RobotModel = ANYMAL_B) -> list[tuple[str, str, np.ndarray]]:
    """(parent, child, joint origin in the parent [m]) per joint, in JOINT_NAMES order."""
    edges = []
    for leg, name in enumerate(LEG_NAMES):
        vectors = model.leg_vectors(leg)
        for j, (parent, child) in enumerate(_PARENT_CHILD):
            edges.append((_link(name, parent), _link(name, child), vectors[j]))
    return edges


def _link(leg_name: str, suffix: str) -> str:
    return BASE_FRAME if suffix == "base" else f"{leg_name}_{suffix}"


def joint_transforms(q: np.ndarray, model: RobotModel = ANYMAL_B) -> list[FrameTransform]:
    """The 12 movable edges at joint angles q (12,) in JOINT_NAMES order [rad], legs LF RF LH RH."""
    return [FrameTransform(parent, child, tuple(float(x) for x in v), tuple(float(x) for x in quat))
            for (parent, child, v), quat in zip(joint_edges(model), joint_quaternions(q))]


def static_transforms(model: RobotModel = ANYMAL_B) -> list[FrameTransform]:
    """The fixed edges: base -> laser, and each <LEG>_SHANK -> <LEG>_FOOT (the foot-sphere centre)."""
    T = model.T_base_laser()
    edges = [_edge(BASE_FRAME, LASER_FRAME, T[:3, 3], T[:3, :3])]
    for leg, name in enumerate(LEG_NAMES):
        edges.append(_edge(f"{name}_SHANK", f"{name}_FOOT", model.leg_vectors(leg)[3], np.eye(3)))
    return edges


def base_transform(position_m: np.ndarray, orientation_xyzw: np.ndarray) -> FrameTransform:
    """odom -> base from the floating base's pose (sim_node's /odom pose)."""
    return FrameTransform(ODOM_FRAME, BASE_FRAME, tuple(float(x) for x in position_m),
                          tuple(float(x) for x in orientation_xyzw))


def chain(edges: list[FrameTransform], parent: str, child: str) -> np.ndarray:
    """T_parent_child (4 x 4) composed along the tree's edges from `parent` down to `child`;
    KeyError when `child` is not below `parent`."""
    up = {e.child: e for e in edges}
    T = np.eye(4)
    frame = child
    while frame != parent:
        if frame not in up:
            raise KeyError(f"{child}: not below {parent} in the given transforms")
        edge = up[frame]
        T = edge.matrix() @ T
        frame = edge.parent
    return T
