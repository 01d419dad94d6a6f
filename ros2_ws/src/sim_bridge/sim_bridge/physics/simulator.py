"""The PyBullet physics core: the ANYmal-B-like robot on one world of a suite (no rclpy).

One `Simulator` owns one PyBullet client (DIRECT, or GUI when asked and a display exists), steps it
at a fixed time step, holds the 12 joints at position targets within the effort limit, and answers
what the sensors and the metrics need: joint states, per-foot contact normal forces, the
ground-truth base pose and twist, the foot positions, the laser scan, and whether the robot fell.

Determinism: `reset()` rebuilds the whole PyBullet world from scratch (resetSimulation), so a run
depends only on the world, the config, the seed and the sequence of calls: the same seed gives a
bit-identical run. The seed drives the laser's range noise; the physics itself has no randomness.

Joints: PyBullet POSITION_CONTROL, a velocity-level motor constraint solved with the contacts
(Bullet's btMultiBodyJointMotor: joint velocity target = qdot + position_gain * (q_target - q) /
time_step - velocity_gain * qdot, i.e. position_gain * (q_target - q) / time_step at the default
velocity_gain 1), with the model's effort limit as the motor's force bound; targets are clipped to
the model's joint limits. The model's velocity limit is not enforced (array position control has no
velocity cap): send smooth targets.

Frames: `world` is the simulator's inertial frame (published as `odom`); `base` is the URDF base
link frame (not PyBullet's base inertial frame, which sits at the base's centre of mass: every base
quantity here is converted to the link frame).

The module is over 400 lines because it is the one owner of the PyBullet client: every call that
touches the physics state (spawn, step, sensors, reset, fall test) lives beside the others.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from sim_bridge.physics.schedule import period_steps
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES, LEG_NAMES, NUM_JOINTS, NUM_LEGS, RobotModel
from sim_bridge.robot.urdf import write_urdf
from sim_bridge.sensors.laser import LaserConfig, LaserScanner
from sim_bridge.worlds.builder import build_pybullet_world
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import WorldSpec

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class SimConfig:
    """Configuration of the physics core and of the rates its outputs are read at."""

    time_step_s: float = 0.0025
    """Fixed physics time step [s] (400 Hz)."""
    seed: int = 0
    """Seed of everything random in a run (the laser's range noise) [-]."""
    solver_iterations: int = 20
    """PyBullet constraint-solver iterations per step [-]."""
    position_gain: float = 0.3
    """PyBullet POSITION_CONTROL position gain [-]: the fraction of the position error the joint
    motor aims to correct per step, within the effort limit (module docstring)."""
    velocity_gain: float = 1.0
    """PyBullet POSITION_CONTROL velocity gain [-]: 1 = the motor's velocity target ignores the
    current joint velocity (fully damped); below 1 keeps part of it."""
    foot_friction: float = 1.0
    """Lateral friction coefficient of the feet [-]. Bullet multiplies the two bodies'
    coefficients; the terrain's is worlds.builder.TERRAIN_LATERAL_FRICTION (1.0), so with it this
    is the effective foot-terrain coefficient."""
    foot_contact_stiffness_n_m: float = 20000.0
    """Normal stiffness of the feet's contacts [N/m] (a soft rubber foot, Bullet's spring-damper
    contact; ~4 mm under a quarter of the robot's weight); 0 = Bullet's default rigid contact
    (ERP/CFM)."""
    foot_contact_damping_n_s_m: float = 1000.0
    """Normal damping of the feet's contacts [N s/m]; used with foot_contact_stiffness_n_m > 0."""
    settle_time_s: float = 0.5
    """Sim time [s] that reset() lets the robot settle in the nominal stance before time 0."""
    laser_enabled: bool = True
    """Whether laser_scan() is available (off: no scanner is built; faster tests)."""
    clock_rate_hz: float = 200.0
    """Rate [Hz] at which clients publish the sim clock; must divide the physics rate."""
    state_rate_hz: float = 100.0
    """Rate [Hz] of joint states, contact forces and odometry; must divide the physics rate."""
    scan_rate_hz: float = LaserConfig.rate_hz
    """Rate [Hz] of laser scans (the Hokuyo's 40 Hz); must divide the physics rate."""
    laser_noise_sigma_m: float = LaserConfig.noise_sigma_m
    """Standard deviation of the laser's Gaussian range noise [m]; 0 = exact ranges."""

    def __post_init__(self) -> None:
        if not (0.0 < self.time_step_s <= 0.01):
            raise ValueError(f"time_step_s: must be in (0, 0.01] s, got {self.time_step_s}")
        if self.solver_iterations < 1:
            raise ValueError(f"solver_iterations: must be >= 1, got {self.solver_iterations}")
        if not (0.0 < self.position_gain <= 1.0):
            raise ValueError(f"position_gain: must be in (0, 1], got {self.position_gain}")
        if not (0.0 <= self.velocity_gain <= 10.0):
            raise ValueError(f"velocity_gain: must be in [0, 10], got {self.velocity_gain}")
        if not (0.0 < self.foot_friction <= 10.0):
            raise ValueError(f"foot_friction: must be in (0, 10], got {self.foot_friction}")
        if not (self.foot_contact_stiffness_n_m >= 0.0 and self.foot_contact_damping_n_s_m >= 0.0):
            raise ValueError(
                "foot_contact_stiffness_n_m, foot_contact_damping_n_s_m: must be >= 0, got "
                f"{self.foot_contact_stiffness_n_m}, {self.foot_contact_damping_n_s_m}"
            )
        if self.foot_contact_stiffness_n_m > 0.0 and not self.foot_contact_damping_n_s_m > 0.0:
            raise ValueError("foot_contact_damping_n_s_m: must be > 0 with a foot_contact_stiffness_n_m")
        if not (0.0 <= self.settle_time_s <= 10.0):
            raise ValueError(f"settle_time_s: must be in [0, 10] s, got {self.settle_time_s}")
        if not (0.0 <= self.laser_noise_sigma_m <= 1.0):
            raise ValueError(f"laser_noise_sigma_m: must be in [0, 1] m, got {self.laser_noise_sigma_m}")
        for name in ("clock_rate_hz", "state_rate_hz", "scan_rate_hz"):
            period_steps(getattr(self, name), self.time_step_s, name)

    def period_steps(self, rate_field: str) -> int:
        """Period in physics steps of the output whose rate is the field `rate_field`."""
        return period_steps(getattr(self, rate_field), self.time_step_s, rate_field)


class Simulator:
    """One robot on one world in PyBullet. See the module docstring for frames and determinism.

    Joint order everywhere: JOINT_NAMES (LF_HAA ... RH_KFE); leg order LEG_NAMES (LF RF LH RH).
    """

    def __init__(
        self,
        world: WorldSpec,
        config: SimConfig = SimConfig(),
        model: RobotModel = ANYMAL_B,
        gui: bool = False,
    ):
        self.world = world
        self.config = config
        self.model = model
        self.geometry = TerrainGeometry.from_spec(world)
        self.laser_config = LaserConfig(rate_hz=config.scan_rate_hz, noise_sigma_m=config.laser_noise_sigma_m)
        # GUI needs a display; without one PyBullet would abort the process, so fall back.
        self.gui_active = bool(gui and os.environ.get("DISPLAY"))
        self._client = pb.connect(pb.GUI if self.gui_active else pb.DIRECT)
        if self._client < 0:
            raise RuntimeError("could not connect to PyBullet")
        self._tmpdir = tempfile.mkdtemp(prefix="sim_bridge_")
        self._urdf_path = write_urdf(os.path.join(self._tmpdir, "anymal.urdf"), model)
        self._q_lo, self._q_hi = model.joint_limits()
        self._q_nominal = np.clip(model.nominal_joint_positions(), self._q_lo, self._q_hi)
        self._forces = [model.effort_limit_nm] * NUM_JOINTS
        self._kp = [config.position_gain] * NUM_JOINTS
        self._kd = [config.velocity_gain] * NUM_JOINTS
        self._T_base_laser = model.T_base_laser()
        self._seed = int(config.seed)
        self._closed = False
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(self, seed: int | None = None) -> None:
        """Rebuild the world, put the robot at the world's start pose in the nominal stance with
        its feet on the terrain, let it settle for config.settle_time_s, and restart time at 0.

        `seed` overrides config.seed for this run (and later resets without a seed).
        """
        if seed is not None:
            self._seed = int(seed)
        cid, cfg = self._client, self.config
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=cfg.time_step_s,
            numSolverIterations=cfg.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        if self.gui_active:
            pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 0, physicsClientId=cid)
        self.terrain_ids = list(build_pybullet_world(self.geometry, cid))

        p_world_base, q_world_base = self._spawn_pose()
        self.robot_id = pb.loadURDF(
            self._urdf_path,
            p_world_base.tolist(),
            q_world_base.tolist(),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        self._index_robot()
        rid = self.robot_id
        pb.changeDynamics(rid, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid)
        soft = {}
        if cfg.foot_contact_stiffness_n_m > 0.0:  # else Bullet's rigid contact
            soft = {
                "contactStiffness": cfg.foot_contact_stiffness_n_m,
                "contactDamping": cfg.foot_contact_damping_n_s_m,
            }
        for link in self._foot_links:
            # Friction anchors hold a standing foot's contact point in place; without them the
            # velocity-level friction constraint lets a standing robot creep (0.08 rad of yaw in
            # 10 s at a 0.3 rad start yaw).
            pb.changeDynamics(
                rid, link, lateralFriction=cfg.foot_friction, frictionAnchor=1, physicsClientId=cid, **soft
            )
        for j, q in zip(self._joint_idx, self._q_nominal):
            pb.resetJointState(rid, j, float(q), 0.0, physicsClientId=cid)
        self._targets = self._q_nominal.copy()
        self._apply_targets()
        if self.gui_active:
            pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 1, physicsClientId=cid)

        self._step_count = 0
        settle_steps = int(round(cfg.settle_time_s / cfg.time_step_s))
        self.step(settle_steps)
        self._step_count = 0
        self._fall: tuple[bool, str] = (False, "")
        self._scanner = (
            LaserScanner(self.laser_config, self.geometry, self._seed) if cfg.laser_enabled else None
        )

    def close(self) -> None:
        """Disconnect from PyBullet and remove the temporary URDF. Idempotent."""
        if not self._closed:
            self._closed = True
            try:
                pb.disconnect(physicsClientId=self._client)
            except pb.error:
                pass
            shutil.rmtree(self._tmpdir, ignore_errors=True)

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    @property
    def seed(self) -> int:
        return self._seed

    # ------------------------------------------------------------------ stepping and control
    @property
    def time_s(self) -> float:
        """Sim time since the end of the last reset [s] (step count x time step, no drift)."""
        return self._step_count * self.config.time_step_s

    @property
    def step_count(self) -> int:
        """Physics steps since the end of the last reset."""
        return self._step_count

    def step(self, n: int = 1) -> None:
        """Advance the physics by n fixed time steps."""
        step, cid = pb.stepSimulation, self._client
        for _ in range(n):
            step(physicsClientId=cid)
        self._step_count += n

    def set_joint_targets(self, q: np.ndarray) -> np.ndarray:
        """Hold the joints at position targets q (12,) [rad], clipped to the joint limits.

        Returns the clipped targets. Raises ValueError for a wrong shape or non-finite values
        (callers validate untrusted input first; the core never applies a NaN).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (NUM_JOINTS,):
            raise ValueError(f"joint targets: expected shape ({NUM_JOINTS},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("joint targets: non-finite value")
        self._targets = np.clip(q, self._q_lo, self._q_hi)
        self._apply_targets()
        return self._targets.copy()

    def joint_targets(self) -> np.ndarray:
        """The position targets being held (12,) [rad], after clipping."""
        return self._targets.copy()

    def _apply_targets(self) -> None:
        pb.setJointMotorControlArray(
            self.robot_id,
            self._joint_idx,
            pb.POSITION_CONTROL,
            targetPositions=self._targets.tolist(),
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self._client,
        )

    # ------------------------------------------------------------------ robot state
    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions [rad], velocities [rad/s], applied motor torques [N m]), each (12,)."""
        states = pb.getJointStates(self.robot_id, self._joint_idx, physicsClientId=self._client)
        a = np.array([(s[0], s[1], s[3]) for s in states])
        return a[:, 0], a[:, 1], a[:, 2]

    def joint_positions(self) -> np.ndarray:
        return self.joint_state()[0]

    def joint_velocities(self) -> np.ndarray:
        return self.joint_state()[1]

    def joint_efforts(self) -> np.ndarray:
        return self.joint_state()[2]

    def _contacts(self) -> tuple:
        return pb.getContactPoints(bodyA=self.robot_id, physicsClientId=self._client)

    def foot_contact_forces(self) -> np.ndarray:
        """Normal contact force on each foot (4,) [N], LF RF LH RH: the sum over the foot link's
        contact points (with the terrain; the robot has no self-collision) of the last step."""
        f = [0.0] * NUM_LEGS
        leg_of = self._leg_of_link
        for c in self._contacts():
            leg = leg_of.get(c[3])
            if leg is not None:
                f[leg] += c[9]
        return np.array(f)

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(p_world_base (3,) [m], q_world_base (4,) xyzw) of the base link frame."""
        p_com, q = pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self._client)
        R = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        # The base inertial frame has the link frame's orientation (checked in _index_robot), so
        # p_world_base = p_world_com - R_world_base @ p_base_com.
        return np.asarray(p_com) - R @ self._p_base_com, np.asarray(q)

    def base_twist(self) -> tuple[np.ndarray, np.ndarray]:
        """(v_world_base (3,) [m/s] of the base link origin, w_world_base (3,) [rad/s]), world axes."""
        v_com, w = pb.getBaseVelocity(self.robot_id, physicsClientId=self._client)
        _, q = pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self._client)
        c = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3) @ self._p_base_com
        # Rigid body: v_origin = v_com + w x (p_origin - p_com) = v_com - w x (R p_base_com).
        wx, wy, wz = w
        w_x_c = (wy * c[2] - wz * c[1], wz * c[0] - wx * c[2], wx * c[1] - wy * c[0])
        return np.subtract(v_com, w_x_c), np.asarray(w)

    def set_base_pose(self, p_world_base: np.ndarray, q_world_base: np.ndarray) -> None:
        """Teleport the base link frame to (p (3,) [m], q (4,) xyzw) at rest; joints unchanged."""
        q = np.asarray(q_world_base, dtype=float) / np.linalg.norm(q_world_base)
        R = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
        p_com = np.asarray(p_world_base, dtype=float) + R @ self._p_base_com
        cid = self._client
        pb.resetBasePositionAndOrientation(self.robot_id, p_com.tolist(), q.tolist(), physicsClientId=cid)
        pb.resetBaseVelocity(self.robot_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)

    def set_robot_state(self, p_world_base: np.ndarray, q_world_base: np.ndarray, q_joints: np.ndarray) -> None:
        """Put the robot in a recorded state (base pose + 12 joint angles [rad]) at rest, to replay
        or render it; the joint targets follow, so a later step() holds the pose."""
        q_joints = np.asarray(q_joints, dtype=float)
        if q_joints.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q_joints)):
            raise ValueError(f"q_joints: expected 12 finite angles, got {q_joints!r}")
        self.set_base_pose(p_world_base, q_world_base)
        for j, q in zip(self._joint_idx, q_joints):
            pb.resetJointState(self.robot_id, j, float(q), 0.0, physicsClientId=self._client)
        self.set_joint_targets(q_joints)

    def T_world_base(self) -> np.ndarray:
        """Homogeneous transform world <- base (4, 4)."""
        p, q = self.base_pose()
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
        T[:3, 3] = p
        return T

    def foot_positions_world(self) -> np.ndarray:
        """Foot sphere centres in the world frame (4, 3) [m], LF RF LH RH."""
        states = pb.getLinkStates(
            self.robot_id, self._foot_links, computeForwardKinematics=1, physicsClientId=self._client
        )
        return np.array([s[4] for s in states])

    # ------------------------------------------------------------------ sensors and status
    def laser_scan(self) -> np.ndarray:
        """One scan (float32 (num_rays,) [m], +inf = no return) from the laser at its mount pose."""
        if self._scanner is None:
            raise RuntimeError("laser_scan: the laser is off (SimConfig.laser_enabled=False)")
        return self._scanner.scan(self.T_world_base() @ self._T_base_laser)

    def T_world_laser(self) -> np.ndarray:
        """Homogeneous transform world <- laser (4, 4)."""
        return self.T_world_base() @ self._T_base_laser

    def fall_status(self) -> tuple[bool, str]:
        """(fell, reason) per shared/DESIGN.md: the trunk touches the terrain, |roll| or |pitch|
        exceeds model.fall_max_tilt_rad, or the base origin is less than
        model.fall_min_base_height_m above the terrain below it.

        Evaluated on the current state when called; the first fall is latched until reset().
        """
        if self._fall[0]:
            return self._fall
        reason = self._fall_reason()
        if reason:
            self._fall = (True, f"t={self.time_s:.3f} s: {reason}")
        return self._fall

    def _fall_reason(self) -> str:
        m = self.model
        if any(c[3] == -1 for c in self._contacts()):
            return "trunk touches the terrain"
        p, q = self.base_pose()
        R = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
        # Z-Y-X (yaw-pitch-roll) Euler angles: pitch = asin(-R20), roll = atan2(R21, R22).
        roll = math.atan2(R[2, 1], R[2, 2])
        pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
        if abs(roll) > m.fall_max_tilt_rad:
            return f"|roll| {abs(roll):.2f} rad > {m.fall_max_tilt_rad:.2f}"
        if abs(pitch) > m.fall_max_tilt_rad:
            return f"|pitch| {abs(pitch):.2f} rad > {m.fall_max_tilt_rad:.2f}"
        clearance = p[2] - float(np.asarray(self.geometry.height_at(p[0], p[1])))
        if not clearance >= m.fall_min_base_height_m:
            return f"base {clearance:.3f} m above the terrain < {m.fall_min_base_height_m:.2f}"
        return ""

    # ------------------------------------------------------------------ rendering
    def render_rgb(
        self,
        width: int = 320,
        height: int = 240,
        distance_m: float = 2.0,
        azimuth_rad: float = 0.8,
        elevation_rad: float = 0.35,
        fov_deg: float = 60.0,
    ) -> np.ndarray:
        """A chase-camera frame (height, width, 3) uint8 from PyBullet's software renderer.

        The camera looks at the base from distance_m, elevation_rad above the horizontal, and
        azimuth_rad about world z from straight behind the robot (positive: to its left).
        """
        T = self.T_world_base()
        p = T[:3, 3]
        yaw = math.atan2(T[1, 0], T[0, 0])  # heading of the base x axis in the world x-y plane
        a = yaw + math.pi - azimuth_rad  # direction from the base to the eye: behind, swung left
        eye = p + distance_m * np.array(
            [math.cos(elevation_rad) * math.cos(a), math.cos(elevation_rad) * math.sin(a), math.sin(elevation_rad)]
        )
        view = pb.computeViewMatrix(eye.tolist(), p.tolist(), [0.0, 0.0, 1.0], physicsClientId=self._client)
        proj = pb.computeProjectionMatrixFOV(fov_deg, width / height, 0.05, 30.0, physicsClientId=self._client)
        _, _, rgba, _, _ = pb.getCameraImage(
            width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self._client
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    # ------------------------------------------------------------------ internals
    def _spawn_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Base pose at the world's start with the nominal stance's lowest foot on the terrain.

        p_world_foot = p_world_base + R(yaw) p_base_foot (FK, sphere centres); the base height is
        the smallest one that keeps every foot sphere on or above the terrain under it:
        z = max_i (h(x_i, y_i) + r - p_base_foot_i,z).
        """
        start = self.world.start
        c, s = math.cos(start.yaw), math.sin(start.yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        p_base_feet = np.asarray(fk_all(self._q_nominal, self.model)).reshape(NUM_LEGS, 3)
        p_xy = np.array([start.x, start.y, 0.0])
        p_world_feet = p_xy + p_base_feet @ R.T
        h = np.asarray(self.geometry.height_at(p_world_feet[:, 0], p_world_feet[:, 1]), dtype=float)
        z = float(np.max(h + self.model.foot_radius_m - p_base_feet[:, 2]))
        q = np.array([0.0, 0.0, math.sin(start.yaw / 2.0), math.cos(start.yaw / 2.0)])
        return np.array([start.x, start.y, z]), q

    def _index_robot(self) -> None:
        cid, rid = self._client, self.robot_id
        joint_by_name, link_by_name = {}, {}
        for j in range(pb.getNumJoints(rid, physicsClientId=cid)):
            info = pb.getJointInfo(rid, j, physicsClientId=cid)
            joint_by_name[info[1].decode()] = j
            link_by_name[info[12].decode()] = j
        missing = [n for n in JOINT_NAMES if n not in joint_by_name]
        missing += [f"{leg}_FOOT" for leg in LEG_NAMES if f"{leg}_FOOT" not in link_by_name]
        if missing:
            raise RuntimeError(f"URDF lacks joints/links {missing}")
        self._joint_idx = [joint_by_name[n] for n in JOINT_NAMES]
        self._foot_links = [link_by_name[f"{leg}_FOOT"] for leg in LEG_NAMES]
        self._leg_of_link = {link: leg for leg, link in enumerate(self._foot_links)}
        dyn = pb.getDynamicsInfo(rid, -1, physicsClientId=cid)
        if max(abs(dyn[4][0]), abs(dyn[4][1]), abs(dyn[4][2])) > 1e-9:
            raise RuntimeError("base inertial frame is rotated; base_pose() assumes it is not")
        self._p_base_com = np.asarray(dyn[3])
