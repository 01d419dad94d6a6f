"""PyBullet bodies of a world, from its TerrainGeometry (the one source of the world's shape).

Every terrain box becomes one static (mass 0) box body; the pit floor is a GEOM_PLANE at
geometry.floor_z. Contact dynamics of all of them (documented here, used by the physics):
lateral friction TERRAIN_LATERAL_FRICTION = 1.0 (rubber foot on concrete is about 0.8-1.0),
no spinning/rolling friction, restitution 0.
"""

from __future__ import annotations

import pybullet as p

from .geometry import TerrainGeometry

TERRAIN_LATERAL_FRICTION = 1.0
TERRAIN_RESTITUTION = 0.0
_COLOURS = {
    "level_even": (0.72, 0.70, 0.66, 1.0),
    "level_odd": (0.60, 0.58, 0.55, 1.0),
    "nosing": (0.45, 0.33, 0.22, 1.0),
    "floor": (0.25, 0.25, 0.28, 1.0),
}


def _set_dynamics(body: int, cid: int) -> None:
    p.changeDynamics(
        body,
        -1,
        lateralFriction=TERRAIN_LATERAL_FRICTION,
        spinningFriction=0.0,
        rollingFriction=0.0,
        restitution=TERRAIN_RESTITUTION,
        physicsClientId=cid,
    )


def build_pybullet_world(geometry: TerrainGeometry, physics_client_id: int) -> list[int]:
    """Create the world's static bodies in the given PyBullet client; returns their body ids
    (the floor plane first, then one per box in geometry.boxes_min order).

    Note: Bullet's ray test against box shapes is a GJK convex cast whose hit points lie up to
    ~1 mm off the true faces (about 0.5 % of a scan's rays, mostly grazing ones; see
    test_laser.py). The simulated laser therefore casts analytically (sensors/laser.py) and uses
    these bodies only for contacts.
    """
    cid = physics_client_id
    plane_col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    # PyBullet has no visual for a plane: draw it as a thin 100 m square just below its surface.
    plane_vis = p.createVisualShape(
        p.GEOM_BOX,
        halfExtents=[50.0, 50.0, 0.005],
        visualFramePosition=[0.0, 0.0, -0.005],
        rgbaColor=_COLOURS["floor"],
        physicsClientId=cid,
    )
    floor = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=plane_col,
        baseVisualShapeIndex=plane_vis,
        basePosition=[0.0, 0.0, geometry.floor_z],
        physicsClientId=cid,
    )
    _set_dynamics(floor, cid)
    bodies = [floor]
    for i, (lo, hi, kind) in enumerate(zip(geometry.boxes_min, geometry.boxes_max, geometry.box_kind)):
        half = ((hi - lo) / 2).tolist()
        centre = ((hi + lo) / 2).tolist()
        colour = _COLOURS["nosing"] if kind == "nosing" else _COLOURS["level_odd" if i % 2 else "level_even"]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=colour, physicsClientId=cid)
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=centre,
            physicsClientId=cid,
        )
        _set_dynamics(body, cid)
        bodies.append(body)
    return bodies
