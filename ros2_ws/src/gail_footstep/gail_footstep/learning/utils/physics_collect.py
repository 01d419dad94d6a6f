"""Expert-labelled states from physics episodes: demonstrations, DART noise and DAgger, in one loop.

One episode runs the physics footstep env (learning.envs.physics: PyBullet, the step controller,
the laser fused into the in-process elevation map). At every set of steps the scripted expert's
plan for the current state is the label (the world's exact geometry, as in `record`); what is
executed is chosen per set:

- the expert's plan (CollectConfig.beta = 1: demonstrations), optionally perturbed (DART, Laskey
  et al. 2017): a stepping leg's x moves by N(0, noise_x_m^2), and with probability keep_prob a
  stepping leg is kept instead, so that the pairs cover the states a slightly wrong learner drifts
  into; the label stays the clean plan;
- or, with probability 1 - beta, the learner's own set (DAgger, Ross, Gordon & Bagnell 2011):
  a callable (map, map centre, base, yaw, feet) -> targets (4, 3), e.g. a FootstepPolicy with no
  safety layer. After takeover_after_sets learner sets in a row that moved the feet's centroid less
  than 1 cm the expert executes the next one (the episode goes on past a learner's dead end).

A perturbed foothold's z is the exact surface + foot radius (the executor is the privileged
expert; only the label matters to the learner).

Arrays per episode (the dataset format of data/dataset.py, which learning.storage.load_demos
reads): map_elevation (N, 200, 200) float32 NaN = unknown, map_centre_xy (N, 2), base_pose (N, 7)
position + quaternion xyzw, feet (N, 8) x, z per leg re the base, action (N, 8) the expert's
displacement (x, z per leg), plus p_feet (N, 4, 3), targets (N, 4, 3) the expert's footholds,
sent (N, 4, 3) the footholds executed, executed (N,) 0 expert, 1 perturbed expert, 2 learner,
t (N,) sim time [s]. No ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from gail_footstep.learning.observation import action_from_targets, feet_vector

EXPERT, PERTURBED, LEARNER = 0, 1, 2
"""What executed a set (the `executed` array)."""


@dataclass(frozen=True)
class CollectConfig:
    """How the sets of a collection episode are executed (module doc)."""

    beta: float = 1.0
    """Probability that the expert (possibly perturbed) executes a set; 1 without a learner [-]."""
    noise_x_m: float = 0.0
    """Std of the x perturbation of each stepping leg of an executed expert set (DART) [m]."""
    keep_prob: float = 0.0
    """Probability that a stepping leg of an executed expert set is kept instead [-]."""
    takeover_after_sets: int = 3
    """Learner sets in a row without 1 cm of progress before the expert executes one [-]."""
    max_sim_time_s: float = 600.0
    """Sim-time limit of one episode [s]."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"beta: must be in [0, 1], got {self.beta}")
        if not (np.isfinite(self.noise_x_m) and 0.0 <= self.noise_x_m <= 0.1):
            raise ValueError(f"noise_x_m: must be in [0, 0.1] m, got {self.noise_x_m}")
        if not 0.0 <= self.keep_prob < 1.0:
            raise ValueError(f"keep_prob: must be in [0, 1), got {self.keep_prob}")
        if int(self.takeover_after_sets) < 1:
            raise ValueError(f"takeover_after_sets: must be >= 1, got {self.takeover_after_sets}")
        if not self.max_sim_time_s > 0.0:
            raise ValueError(f"max_sim_time_s: must be > 0, got {self.max_sim_time_s}")


def perturb_targets(targets: np.ndarray, feet: np.ndarray, geometry, rng: np.random.Generator, noise_x_m: float,
                    keep_prob: float, foot_radius_m: float) -> np.ndarray:
    """The expert's targets (4, 3) with each stepping leg (|dx| > 1 cm or |dz| > 1 cm) kept with
    probability keep_prob, else moved by N(0, noise_x_m^2) in x and put on the exact surface."""
    out = np.asarray(targets, dtype=float).copy()
    feet = np.asarray(feet, dtype=float)
    for leg in range(4):
        if np.all(np.abs(out[leg] - feet[leg]) <= 0.01):
            continue
        if rng.random() < keep_prob:
            out[leg] = feet[leg]
            continue
        if noise_x_m > 0.0:
            out[leg, 0] += float(rng.normal(0.0, noise_x_m))
            out[leg, 2] = float(geometry.height_at(out[leg, 0], out[leg, 1])) + foot_radius_m
    return out


def collect_episode(world, seed: int, config: CollectConfig = CollectConfig(),
                    learner: Callable | None = None) -> tuple[dict, dict]:
    """(arrays of the module doc, stats) of one physics episode on WorldSpec `world`. stats:
    world, seed, sets, by_expert, perturbed, by_learner, takeovers, traversed, fell, stalled,
    sim_time_s, learner_only (every set executed by the learner and the world traversed)."""
    from gail_footstep.learning.envs.physics import PhysicsEnvConfig, PhysicsFootstepEnv
    from sim_bridge.robot.model import ANYMAL_B

    if learner is None and config.beta < 1.0:
        raise ValueError("collect_episode: beta < 1 needs a learner")
    rng = np.random.default_rng([int(seed), 7])
    env = PhysicsFootstepEnv(replace(PhysicsEnvConfig(), max_sets=10**6, max_sim_time_s=config.max_sim_time_s),
                             worlds=[world])
    rows: dict[str, list] = {k: [] for k in ("map_elevation", "map_centre_xy", "base_pose", "feet", "action", "p_feet",
                                            "targets", "sent", "executed", "t")}
    stats = {"world": world.name, "seed": int(seed), "sets": 0, "by_expert": 0, "perturbed": 0, "by_learner": 0,
             "takeovers": 0}
    try:
        env.reset(seed=int(seed), options={"world": world.name})
        no_progress = 0
        while env._ticks is not None:
            feet, p_base, yaw = env.feet, env.p_base, env.yaw_rad
            label = env.planner.plan(feet, p_base, yaw)
            if label is None:
                env.step_targets(None)
                continue
            p, q = env.sim.base_pose()
            centre = env.map_centre_xy()
            use_learner = (
                learner is not None and no_progress < config.takeover_after_sets and rng.random() >= config.beta
            )
            if learner is not None and no_progress >= config.takeover_after_sets:
                stats["takeovers"] += 1
            if use_learner:
                executed, how = np.asarray(learner(env.map.elevation, centre, p_base, yaw, feet), dtype=float), LEARNER
                stats["by_learner"] += 1
            elif config.noise_x_m > 0.0 or config.keep_prob > 0.0:
                executed = perturb_targets(label, feet, env.geometry, rng, config.noise_x_m, config.keep_prob,
                                           ANYMAL_B.foot_radius_m)
                how = PERTURBED if not np.allclose(executed, label) else EXPERT
                stats["perturbed" if how == PERTURBED else "by_expert"] += 1
            else:
                executed, how = label, EXPERT
                stats["by_expert"] += 1
            rows["map_elevation"].append(np.asarray(env.map.elevation, dtype=np.float32).copy())
            rows["map_centre_xy"].append(np.asarray(centre, dtype=float))
            rows["base_pose"].append(np.concatenate([np.asarray(p, float), np.asarray(q, float)]))
            rows["feet"].append(feet_vector(feet, p_base))
            rows["action"].append(action_from_targets(label, feet))
            rows["p_feet"].append(feet.copy())
            rows["targets"].append(np.asarray(label, dtype=float))
            rows["sent"].append(np.asarray(executed, dtype=float).copy())
            rows["executed"].append(how)
            rows["t"].append(float(env.sim.time_s))
            stats["sets"] += 1
            x0 = float(np.mean(feet[:, 0]))
            env.step_targets(executed)
            if env._ticks is not None:
                moved = float(np.mean(env.feet[:, 0])) - x0 >= 0.01
                no_progress = 0 if moved or not use_learner else no_progress + 1
        rec = env.record or {}
    finally:
        env.close()
    stats.update(traversed=bool(rec.get("traversed")), fell=bool(rec.get("fell")), stalled=bool(rec.get("stalled")),
                 sim_time_s=float(rec.get("sim_time_s", 0.0)))
    stats["learner_only"] = bool(stats["traversed"] and stats["by_learner"] == stats["sets"])
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    if not rows["action"]:
        arrays = {
            k: np.zeros((0,) + s)
            for k, s in (
                ("map_elevation", (200, 200)),
                ("map_centre_xy", (2,)),
                ("base_pose", (7,)),
                ("feet", (8,)),
                ("action", (8,)),
                ("p_feet", (4, 3)),
                ("targets", (4, 3)),
                ("sent", (4, 3)),
                ("executed", ()),
                ("t", ()),
            )
        }
    arrays["map_elevation"] = arrays["map_elevation"].astype(np.float32)
    arrays["executed"] = arrays["executed"].astype(np.int8)
    return arrays, stats
