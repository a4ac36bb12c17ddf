"""How the planning world's set-up grows with the map's boxes (issue 16, item 6): `MapWorld` registers each
merged box of the map as a collision geometry and builds a SceneGraphCollisionChecker on them, once per map
revision a plan meets. This times both steps on N random 0.1 m boxes, as `twin/motion/planner.py` builds them.

    python bench/planning_world.py [N ...]      (default: 500 1000 2000)
"""
from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.geometry import Box, Sphere
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.math import RigidTransform
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker


def set_up_seconds(n: int, seed: int = 0) -> tuple[float, float]:
    """(register and finalize, build the checker) seconds for n boxes welded to the world and one drone."""
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    friction = CoulombFriction(0.6, 0.5)
    for i, p in enumerate(rng.uniform(-10, 10, (n, 3))):
        plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(p), Box(0.1, 0.1, 0.1), f"v{i}", friction)
    inst = plant.AddModelInstance("robot")
    light = SpatialInertia(1e-3, np.zeros(3), UnitInertia.SolidSphere(0.01))
    parent = plant.world_frame()
    for j, axis in enumerate(np.eye(3)):
        body = plant.AddRigidBody(f"link_{j}", inst, light)
        plant.AddJoint(PrismaticJoint(f"joint_{j}", parent, body.body_frame(), axis, -1e4, 1e4))
        parent = body.body_frame()
    plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(0.3), "body", friction)
    plant.Finalize()
    t1 = time.perf_counter()
    SceneGraphCollisionChecker(model=builder.Build(), robot_model_instances=[inst], edge_step_size=0.05,
                               env_collision_padding=0.1, self_collision_padding=0.0)
    return t1 - t0, time.perf_counter() - t1


if __name__ == "__main__":
    sizes = [int(a) for a in sys.argv[1:]] or [500, 1000, 2000]
    rows = [(n, *set_up_seconds(n)) for n in sizes]
    for n, reg, chk in rows:
        print(f"{n:5d} boxes: register + finalize {reg:6.2f} s, checker {chk:6.2f} s")
    if len(rows) > 1:
        n, reg, chk = np.array(rows).T
        print(f"fitted exponents: register {np.polyfit(np.log(n), np.log(reg), 1)[0]:.2f}, "
              f"checker {np.polyfit(np.log(n), np.log(chk), 1)[0]:.2f}")
