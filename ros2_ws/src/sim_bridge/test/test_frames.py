"""The TF tree's transforms (sim_bridge.robot.frames) against hand-computed values.

The leg vectors of ANYMAL_B (model.leg_vectors, leg LF): base->HAA (0.277, 0.116, 0),
HAA->HFE (0.0635, 0.041, 0), HFE->KFE (0, 0.109, -0.25), KFE->foot centre (0.1, -0.02, -0.298);
the other legs mirror x (hind) and y (right). The laser sits at (0.3, 0, 0.1), pitched 0.8 rad.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.robot.frames import base_transform, chain, joint_transforms, static_transforms
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES


def _tree(q):
    return joint_transforms(q) + static_transforms()


def _q(**angles):
    q = np.zeros(len(JOINT_NAMES))
    for name, value in angles.items():
        q[JOINT_NAMES.index(name)] = value
    return q


def test_laser_mount_is_the_hand_computed_transform():
    (laser,) = [e for e in static_transforms() if e.child == "laser"]
    assert laser.parent == "base"
    np.testing.assert_allclose(laser.translation_m, (0.3, 0.0, 0.1), atol=1e-12)
    # a rotation of 0.8 rad about +y: (0, sin 0.4, 0, cos 0.4)
    np.testing.assert_allclose(laser.rotation_xyzw, (0.0, 0.389418342, 0.0, 0.921060994), atol=1e-9)


@pytest.mark.parametrize(
    "q, leg, expected",
    [
        # LF at q = 0: the sum of the four vectors
        (_q(), "LF", (0.4405, 0.246, -0.548)),
        # LF with HFE = 90 deg: Ry(90) maps (x, y, z) -> (z, y, -x) on HFE->KFE + KFE->foot = (0.1, 0.089, -0.548)
        (_q(LF_HFE=math.pi / 2), "LF", (0.277 + 0.0635 - 0.548, 0.246, -0.1)),
        # RH at q = 0: LF mirrored in x and y
        (_q(), "RH", (-0.4405, -0.246, -0.548)),
        # RH with HAA = 90 deg: Rx(90) maps (x, y, z) -> (x, -z, y) on HAA->foot = (-0.1635, -0.13, -0.548)
        (_q(RH_HAA=math.pi / 2), "RH", (-0.277 - 0.1635, -0.116 + 0.548, -0.13)),
    ],
)
def test_foot_frames_are_the_hand_computed_positions(q, leg, expected):
    T = chain(_tree(q), "base", f"{leg}_FOOT")
    np.testing.assert_allclose(T[:3, 3], expected, atol=1e-9)
    if not np.any(q):
        np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)  # links parallel to the base at q = 0


def test_the_tree_at_the_nominal_stance_is_the_kinematics_fk():
    q = ANYMAL_B.nominal_joint_positions()
    feet = fk_all(q)
    for leg, name in enumerate(("LF", "RF", "LH", "RH")):
        np.testing.assert_allclose(chain(_tree(q), "base", f"{name}_FOOT")[:3, 3], feet[leg], atol=1e-9)


def test_every_link_hangs_from_base_and_odom_tops_the_tree():
    q = ANYMAL_B.nominal_joint_positions()
    edges = _tree(q) + [base_transform(np.array([1.0, 2.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0]))]
    children = [e.child for e in edges]
    assert len(children) == len(set(children)) == 1 + 1 + 4 * 4  # base, laser, 4 x (HIP THIGH SHANK FOOT)
    np.testing.assert_allclose(chain(edges, "odom", "laser")[:3, 3], (1.3, 2.0, 0.6), atol=1e-12)
    with pytest.raises(KeyError, match="LF_FOOT: not below laser"):
        chain(edges, "laser", "LF_FOOT")
