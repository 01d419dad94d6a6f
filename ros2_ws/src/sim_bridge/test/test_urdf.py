"""The generated URDF: structure, limits and masses from the model, and PyBullet agreeing with FK."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest

from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES, LEG_NAMES
from sim_bridge.robot.transforms import make_T, quat_to_matrix, rpy_to_matrix
from sim_bridge.robot.urdf import build_urdf, split_rigid_body, write_urdf

AXES = {"HAA": [1.0, 0.0, 0.0], "HFE": [0.0, 1.0, 0.0], "KFE": [0.0, 1.0, 0.0]}


def _floats(s: str) -> np.ndarray:
    return np.array([float(x) for x in s.split()])


def _P(d: np.ndarray) -> np.ndarray:
    """Parallel-axis matrix |d|^2 I - d d^T."""
    return d @ d * np.eye(3) - np.outer(d, d)


def _inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    el = link.find("inertial")
    i = el.find("inertia").attrib
    I = np.array(
        [[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]], float
    )
    return float(el.find("mass").attrib["value"]), _floats(el.find("origin").attrib["xyz"]), I


@pytest.fixture(scope="module")
def root() -> ET.Element:
    return ET.fromstring(build_urdf(ANYMAL_B))


@pytest.fixture(scope="module")
def bullet(tmp_path_factory):
    """(client, body, joint index by name, link index by name), fixed base at the world origin."""
    path = write_urdf(tmp_path_factory.mktemp("urdf") / "anymal.urdf", ANYMAL_B)
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(path, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    joints, links = {}, {}
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        info = pb.getJointInfo(body, i, physicsClientId=cid)
        joints[info[1].decode()] = i
        links[info[12].decode()] = i
    yield cid, body, joints, links
    pb.disconnect(cid)


def test_write_urdf_writes_build_urdf(tmp_path):
    path = write_urdf(tmp_path / "sub" / "robot.urdf")
    assert path == str(tmp_path / "sub" / "robot.urdf")
    assert open(path, encoding="utf-8").read() == build_urdf()


def test_links_and_joints(root):
    links = {link.attrib["name"] for link in root.findall("link")}
    expected = {"base", "laser"} | {f"{leg}_{part}" for leg in LEG_NAMES for part in ("HIP", "THIGH", "SHANK", "FOOT")}
    assert links == expected
    revolute = [j for j in root.findall("joint") if j.attrib["type"] == "revolute"]
    assert [j.attrib["name"] for j in revolute] == list(JOINT_NAMES)
    fixed = {j.attrib["name"]: (j.find("parent").attrib["link"], j.find("child").attrib["link"])
             for j in root.findall("joint") if j.attrib["type"] == "fixed"}
    assert fixed == {**{f"{leg}_FOOT_FIXED": (f"{leg}_SHANK", f"{leg}_FOOT") for leg in LEG_NAMES},
                     "laser_fixed": ("base", "laser")}


def test_revolute_axes_limits_effort_velocity(root):
    lo, hi = ANYMAL_B.joint_limits()
    by_name = {j.attrib["name"]: j for j in root.findall("joint")}
    for i, name in enumerate(JOINT_NAMES):
        j = by_name[name]
        np.testing.assert_array_equal(_floats(j.find("axis").attrib["xyz"]), AXES[name[-3:]])
        np.testing.assert_array_equal(_floats(j.find("origin").attrib["rpy"]), [0, 0, 0])
        lim = {k: float(v) for k, v in j.find("limit").attrib.items()}
        assert lim == pytest.approx({"lower": lo[i], "upper": hi[i], "effort": ANYMAL_B.effort_limit_nm,
                                     "velocity": ANYMAL_B.velocity_limit_rad_s}, abs=1e-9)


def test_total_mass_and_physical_inertias(root):
    total = 0.0
    for link in root.findall("link"):
        m, _, I = _inertial(link)
        eig = np.linalg.eigvalsh(I)
        assert m > 0 and eig[0] > 0 and 2 * eig.max() <= eig.sum() + 1e-15, link.attrib["name"]
        total += m
    assert total == pytest.approx(ANYMAL_B.total_mass_kg, abs=1e-6)
    # anymal.md: 30.42 kg for the B URDF's links, plus the 0.21 kg scanner.
    assert total == pytest.approx(30.42 + 0.21, abs=0.01)


@pytest.mark.parametrize("leg", range(4))
def test_shank_plus_foot_is_the_models_lumped_shank(root, leg):
    name = LEG_NAMES[leg]
    links = {link.attrib["name"]: link for link in root.findall("link")}
    m_s, c_s, I_s = _inertial(links[f"{name}_SHANK"])
    m_f, c_f, I_f = _inertial(links[f"{name}_FOOT"])
    c_f = c_f + ANYMAL_B.leg_vectors(leg)[3]  # FOOT frame sits at the sphere centre, in SHANK axes
    m = m_s + m_f
    c = (m_s * c_s + m_f * c_f) / m
    I = I_s + m_s * _P(c_s - c) + I_f + m_f * _P(c_f - c)  # parallel-axis theorem
    flip = np.array([1.0 if leg < 2 else -1.0, 1.0 if leg % 2 == 0 else -1.0, 1.0])
    assert m == pytest.approx(ANYMAL_B.shank_mass_kg, abs=1e-9)
    assert m_f == pytest.approx(ANYMAL_B.foot_mass_kg, abs=1e-12)
    np.testing.assert_allclose(c, np.array(ANYMAL_B.shank_com_m) * flip, atol=1e-8)
    np.testing.assert_allclose(I, np.diag(ANYMAL_B.shank_inertia_kgm2), atol=1e-8)


def test_split_rigid_body_refuses_non_physical_rest():
    with pytest.raises(ValueError, match="part_mass_kg"):
        split_rigid_body(1.0, np.zeros(3), np.eye(3) * 1e-3, 1.5, np.zeros(3), np.eye(3) * 1e-4)
    with pytest.raises(ValueError, match="part_mass_kg"):  # a heavy far part leaves negative inertia
        split_rigid_body(1.0, np.zeros(3), np.eye(3) * 1e-3, 0.5, np.array([0.0, 0.0, 0.5]), np.zeros((3, 3)))


def test_collision_shapes(root):
    links = {link.attrib["name"]: link for link in root.findall("link")}
    base = links["base"].find("collision")
    np.testing.assert_allclose(_floats(base.find("geometry/box").attrib["size"]), ANYMAL_B.base_box_size_m)
    np.testing.assert_allclose(_floats(base.find("origin").attrib["xyz"]), ANYMAL_B.base_box_centre_m)
    assert links["laser"].find("collision") is None
    for leg, name in enumerate(LEG_NAMES):
        foot = links[f"{name}_FOOT"].find("collision")
        assert float(foot.find("geometry/sphere").attrib["radius"]) == ANYMAL_B.foot_radius_m
        np.testing.assert_array_equal(_floats(foot.find("origin").attrib["xyz"]), [0, 0, 0])
        # Thigh and shank cylinders run from the link origin to the next joint / the sphere centre.
        for part, v in (("THIGH", ANYMAL_B.leg_vectors(leg)[2]), ("SHANK", ANYMAL_B.leg_vectors(leg)[3])):
            col = links[f"{name}_{part}"].find("collision")
            axis = rpy_to_matrix(*_floats(col.find("origin").attrib["rpy"])) @ [0.0, 0.0, 1.0]
            np.testing.assert_allclose(axis, v / np.linalg.norm(v), atol=1e-8)
            np.testing.assert_allclose(_floats(col.find("origin").attrib["xyz"]), v / 2, atol=1e-8)
            length = float(col.find("geometry/cylinder").attrib["length"])
            assert length == pytest.approx(np.linalg.norm(v), abs=1e-8)
            assert float(col.find("geometry/cylinder").attrib["radius"]) < ANYMAL_B.foot_radius_m


def test_pybullet_loads_masses_and_base_inertial(tmp_path):
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(write_urdf(tmp_path / "a.urdf"), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = pb.getNumJoints(body, physicsClientId=cid)
        total = sum(pb.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in range(-1, n))
        assert total == pytest.approx(ANYMAL_B.total_mass_kg, abs=1e-6)
        info = pb.getDynamicsInfo(body, -1, physicsClientId=cid)
        np.testing.assert_allclose(info[2], ANYMAL_B.base_inertia_kgm2, atol=1e-9)  # from the file
        # PyBullet's base position is its inertial frame: base_com_m off the URDF base frame.
        np.testing.assert_allclose(info[3], ANYMAL_B.base_com_m, atol=1e-9)
    finally:
        pb.disconnect(cid)


def test_fk_agrees_with_pybullet_foot_links(bullet):
    cid, body, joints, links = bullet
    lo, hi = ANYMAL_B.joint_limits()
    rng = np.random.default_rng(7)
    q = rng.uniform(lo, hi, size=(200, 12))
    q[0] = 0.0
    q[1] = ANYMAL_B.nominal_joint_positions()
    p_fk = fk_all(q)
    err = 0.0
    for k in range(len(q)):
        for j, name in enumerate(JOINT_NAMES):
            pb.resetJointState(body, joints[name], q[k, j], physicsClientId=cid)
        for leg, name in enumerate(LEG_NAMES):
            state = pb.getLinkState(body, links[f"{name}_FOOT"], computeForwardKinematics=True, physicsClientId=cid)
            err = max(err, float(np.abs(np.array(state[4]) - p_fk[k, leg]).max()))  # [4]: URDF link frame
    assert err < 1e-3, f"max |FK - PyBullet| = {err:.3g} m"


def test_laser_link_pose_is_T_base_laser(bullet):
    cid, body, _, links = bullet
    state = pb.getLinkState(body, links["laser"], computeForwardKinematics=True, physicsClientId=cid)
    T = make_T(np.array(state[4]), quat_to_matrix(np.array(state[5])))
    np.testing.assert_allclose(T, ANYMAL_B.T_base_laser(), atol=1e-6)  # PyBullet keeps ~1e-7 (float parse)
