"""Is a robot pose collision-free? Drake's signed-distance queries against the environment's proximity geometry.

Ground robots are checked at two heights of their body (a point at the radius + clearance height, plus a
5 cm allowance for floors above z = 0, and one at the top of the body), aerial robots at their centre; the
robots' own geometry is ignored. Scene meshes have no proximity geometry (Drake would use their convex hull),
so they are checked by 64 rays of the required length from those points (Embree).
"""
from __future__ import annotations

import numpy as np

from .bodies import ROBOT_RADIUS
from .diagram import Twin, pose_robots, robot_frame_ids

GROUND_BODY_TOP = 0.5  # m, the top of the ground robot's collision cylinder
FLOOR_TOLERANCE = 0.05  # m: a floor may stand this far above z = 0 (scanned scenes) and is not an obstacle


class ClearanceChecker:
    """free(kind, params) -> bool for the robots of a built twin (the context's robot poses do not matter)."""

    def __init__(self, twin: Twin, clearance_by_kind: dict[str, float]):
        self.scene_graph = twin.scene_graph
        self.context = twin.diagram.CreateDefaultContext()
        pose_robots(twin, self.context, {})  # all parked: renders from here show the environment alone
        sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        self.query = self.scene_graph.get_query_output_port().Eval(sg_context)
        inspector = self.query.inspector()
        self.robot_frames = robot_frames = robot_frame_ids(twin)
        self.robot_geometries = {g for f in robot_frames for g in inspector.GetGeometries(f)}
        self.required = {k: ROBOT_RADIUS[k] + c for k, c in clearance_by_kind.items()}
        self._mesh_rays = _mesh_ray_scene(self.query, robot_frames)

    def distance(self, p_W: np.ndarray, threshold: float) -> float:
        """Distance from p_W to the nearest environment geometry (capped at `threshold`)."""
        best = threshold
        for r in self.query.ComputeSignedDistanceToPoint(np.asarray(p_W, float), threshold):
            if r.id_G not in self.robot_geometries:
                best = min(best, r.distance)
        return best

    def free(self, kind: str, params, *, need: float | None = None) -> bool:
        """Does the robot fit at `params` with its clearance (or with `need` m from its centre line, e.g. its
        bare radius to test for contact)?"""
        need = self.required[kind] if need is None else need
        if kind == "ground":
            x, y = params[0], params[1]
            points = [(x, y, need + FLOOR_TOLERANCE), (x, y, max(need + FLOOR_TOLERANCE, GROUND_BODY_TOP))]
        else:
            points = [(params[0], params[1], params[2])]
        if not all(self.distance(p, need + 0.05) >= need for p in points):
            return False
        return self._mesh_rays is None or not any(_mesh_within(self._mesh_rays, p, need) for p in points)


def _sphere_directions(n: int = 64) -> np.ndarray:
    """n nearly uniform unit vectors (Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


DIRECTIONS = _sphere_directions()


def _mesh_ray_scene(query, robot_frames):
    """An Embree scene of the environment's perception meshes (they have no proximity geometry), or None."""
    from pydrake.geometry import GeometrySet, Mesh, Role
    from ..placement.visibility import ray_scene
    from .geometry import shape_triangles
    inspector = query.inspector()
    Vs, Fs, n = [], [], 0
    for gid in inspector.GetGeometryIds(GeometrySet(inspector.GetAllGeometryIds()), Role.kPerception):
        shape = inspector.GetShape(gid)
        if inspector.GetFrameId(gid) in robot_frames or not isinstance(shape, Mesh):
            continue
        if inspector.GetProximityProperties(gid) is not None:
            continue
        V, F = shape_triangles(shape)
        X = query.GetPoseInWorld(gid)
        Vs.append(V @ X.rotation().matrix().T + X.translation())
        Fs.append(F + n)
        n += len(V)
    return ray_scene(np.vstack(Vs), np.vstack(Fs)) if Vs else None


def _mesh_within(scene, p_W, radius: float) -> bool:
    """Does any of 64 rays from p_W hit a mesh triangle closer than `radius`?"""
    o = np.broadcast_to(np.asarray(p_W, np.float32), DIRECTIONS.shape)
    hit = scene.run(np.ascontiguousarray(o), np.ascontiguousarray(DIRECTIONS * radius, np.float32),
                    dists=np.ones(len(o), np.float32), query="OCCLUDED")
    return bool((np.asarray(hit) != -1).any())
