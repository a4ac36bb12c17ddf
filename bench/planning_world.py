"""The planning world's set-up and queries against the map's boxes (issue 16, item 6): `MapWorld` (coal, since
session 14) beside the Drake SceneGraphCollisionChecker it replaced, on N random 0.1 m boxes and one drone.

    python bench/planning_world.py [N ...]      (default: 500 1000 2000)

SceneGraph's collision filters grow as the square of its geometries, so the Drake world's set-up grows faster
than N² (session 13: exponent 2.4); coal's broad-phase tree grows as N log N.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from twin.motion.collision import MapWorld  # noqa: E402

QUERIES = 2000


def drake_seconds(centres: np.ndarray, queries: np.ndarray) -> tuple[float, float]:
    """(set-up, per query) seconds of the Drake checker on boxes at `centres` and one drone (r = 0.3 m)."""
    t0 = time.perf_counter()
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    friction = CoulombFriction(0.6, 0.5)
    for i, p in enumerate(centres):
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
    checker = SceneGraphCollisionChecker(model=builder.Build(), robot_model_instances=[inst], edge_step_size=0.05,
                                         env_collision_padding=0.1, self_collision_padding=0.0)
    t1 = time.perf_counter()
    checker.CheckConfigsCollisionFree(list(queries))
    return t1 - t0, (time.perf_counter() - t1) / len(queries)


def coal_seconds(centres: np.ndarray, queries: np.ndarray) -> tuple[float, float, np.ndarray]:
    t0 = time.perf_counter()
    world = MapWorld(centres, 0.1, bounds_lo=[-10, -10, -10], bounds_hi=[10, 10, 10], close=0, floor_z=-20.0)
    world.num_boxes("aerial")  # builds the drone's world
    t1 = time.perf_counter()
    free = world.free_many("aerial", queries)
    return t1 - t0, (time.perf_counter() - t1) / len(queries), free


if __name__ == "__main__":
    sizes = [int(a) for a in sys.argv[1:]] or [500, 1000, 2000]
    rows = []
    for n in sizes:
        rng = np.random.default_rng(0)
        centres = (np.floor(rng.uniform(-10, 10, (n, 3)) / 0.1) + 0.5) * 0.1
        queries = rng.uniform(-10, 10, (QUERIES, 3))
        d_set, d_q = drake_seconds(centres, queries)
        c_set, c_q, _ = coal_seconds(centres, queries)
        rows.append((n, d_set, c_set))
        print(f"{n:5d} boxes: set-up Drake {d_set:6.2f} s, coal {c_set:6.3f} s ({d_set / c_set:,.0f}x); per query "
              f"Drake {1e6 * d_q:6.0f} us, coal {1e6 * c_q:5.0f} us ({d_q / c_q:.1f}x)")
    if len(rows) > 1:
        n, d, c = np.array(rows).T
        print(f"fitted exponents of the set-up: Drake {np.polyfit(np.log(n), np.log(d), 1)[0]:.2f}, "
              f"coal {np.polyfit(np.log(n), np.log(c), 1)[0]:.2f}")
