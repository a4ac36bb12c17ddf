"""Is a robot pose collision-free? Exact checks of the robots' own bodies against the true geometry (coal).

Every environment geometry of the SceneGraph (perception and proximity roles; the robots' own left out) becomes
a coal object: primitives as themselves, meshes as a bounding-volume hierarchy of their triangles, so a mesh is
checked exactly and not as the convex hull Drake's point contact would use. A robot's body is its model's
collision shape (`bodies.BODIES`): the ground robot's cylinder from FLOOR_TOLERANCE above z = 0 to its top, the
aerial robot's sphere about its centre. A clearance c inflates the body by c (radius, and the cylinder's top).

Limit: a mesh is a surface here, so a body wholly inside a closed mesh (inside a solid larger than itself) is not
seen; every other overlap is, to coal's tolerance (about 1e-6 m).
"""
from __future__ import annotations

import numpy as np

from .bodies import BODIES, ROBOT_RADIUS
from .diagram import Twin, pose_robots, robot_frame_ids

# m: the ground robot's body starts this far above z = 0, what a real base clears (1-2 cm); anything lower (a
# floor, a mat, a cable) is not an obstacle, and anything higher is
FLOOR_TOLERANCE = 0.02
CLEARANCE_CAP = 0.5  # m: `clearance` reports at most this (farther is far enough for every record)


def coal_geometry(shape):
    """The coal geometry of a Drake shape in its own frame (a mesh: its triangles, non-convex, a surface; a
    Convex: its hull, a solid)."""
    import coal
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, HalfSpace, Mesh, Sphere
    from .geometry import shape_triangles
    if isinstance(shape, Box):
        return coal.Box(shape.width(), shape.depth(), shape.height())
    if isinstance(shape, Cylinder):
        return coal.Cylinder(shape.radius(), shape.length())
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius())
    if isinstance(shape, Capsule):
        return coal.Capsule(shape.radius(), shape.length())
    if isinstance(shape, Ellipsoid):
        return coal.Ellipsoid(shape.a(), shape.b(), shape.c())
    if isinstance(shape, HalfSpace):
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)  # Drake's: z <= 0 in its frame
    if isinstance(shape, Convex):  # Drake's Convex is the mesh's hull, a solid: so is coal's (GJK)
        V, _ = shape_triangles(Mesh(shape.source(), shape.scale3()))
        points = coal.StdVec_Vec3s()
        for p in np.asarray(V, float):
            points.append(p)
        return coal.Convex.convexHull(points, False, "")
    if isinstance(shape, Mesh):
        V, F = shape_triangles(shape)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(F), len(V))
        bvh.addVertices(np.ascontiguousarray(V, float))
        bvh.addTriangles(np.ascontiguousarray(F, np.int64))
        bvh.endModel()
        return bvh
    raise ValueError(f"no exact collision check for a {type(shape).__name__}")


def transform(R: np.ndarray, p: np.ndarray):
    import coal
    return coal.Transform3s(np.asarray(R, float), np.asarray(p, float))


def environment_objects(query, robot_frames) -> list:
    """coal CollisionObjects of every environment geometry (perception or proximity role, not on a robot's
    frame), in the world frame; a shape given in both roles at the same pose counts once."""
    import coal
    from pydrake.geometry import GeometrySet, Role
    inspector = query.inspector()
    every = GeometrySet(inspector.GetAllGeometryIds())
    seen, objects = set(), []
    for role in (Role.kProximity, Role.kPerception):
        for gid in inspector.GetGeometryIds(every, role):
            if inspector.GetFrameId(gid) in robot_frames:
                continue
            shape, X_WG = inspector.GetShape(gid), query.GetPoseInWorld(gid)
            key = (repr(shape), tuple(np.round(X_WG.GetAsMatrix4().ravel(), 9)))
            if key in seen:
                continue
            seen.add(key)
            objects.append(coal.CollisionObject(coal_geometry(shape), transform(X_WG.rotation().matrix(),
                                                                                 X_WG.translation())))
    return objects


def body_shape(kind: str, inflate: float):
    """The coal shape of a robot's collision body grown by `inflate` m (radius; the ground cylinder's top)."""
    import coal
    body = BODIES[kind]
    if body.shape == "sphere":
        return coal.Sphere(body.radius + inflate)
    return coal.Cylinder(body.radius + inflate, body.height + inflate - FLOOR_TOLERANCE)


def body_position(kind: str, params, inflate: float) -> np.ndarray:
    """p_W of the body shape's centre for robot parameters (ground: x, y, yaw; aerial: x, y, z, yaw)."""
    body = BODIES[kind]
    if body.shape == "sphere":
        return np.array([params[0], params[1], params[2]], float)
    return np.array([params[0], params[1], 0.5 * (FLOOR_TOLERANCE + body.height + inflate)], float)


class ClearanceChecker:
    """free(kind, params) -> bool for the robots of a built twin (the context's robot poses do not matter):
    exact, the robots' bodies against every environment geometry (module docstring)."""

    def __init__(self, twin: Twin, clearance_by_kind: dict[str, float]):
        import coal
        self.scene_graph = twin.scene_graph
        self.context = twin.diagram.CreateDefaultContext()
        pose_robots(twin, self.context, {})  # all parked: renders from here show the environment alone
        sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        self.query = self.scene_graph.get_query_output_port().Eval(sg_context)
        self.robot_frames = robot_frame_ids(twin)
        self.required = {k: ROBOT_RADIUS[k] + c for k, c in clearance_by_kind.items()}
        self._objects = environment_objects(self.query, self.robot_frames)  # the manager holds pointers to them
        self._manager = coal.DynamicAABBTreeCollisionManager()
        for o in self._objects:
            self._manager.registerObject(o)
        self._manager.setup()
        self._bodies: dict[tuple[str, float], object] = {}

    def _body(self, kind: str, params, inflate: float):
        import coal
        key = (kind, round(float(inflate), 9))
        if key not in self._bodies:
            if len(self._bodies) >= 64:  # `clearance` bisects over many sizes: keep the cache small
                self._bodies.clear()
            self._bodies[key] = coal.CollisionObject(body_shape(kind, inflate), transform(np.eye(3), np.zeros(3)))
        body = self._bodies[key]
        body.setTransform(transform(np.eye(3), body_position(kind, params, inflate)))  # round bodies: yaw-free
        body.computeAABB()
        return body

    def free(self, kind: str, params, *, need: float | None = None) -> bool:
        """Does the robot's body, grown to `need` m from its centre line (default: its radius + clearance; its
        bare radius tests contact), touch no environment geometry at `params`?"""
        import coal
        need = self.required[kind] if need is None else need
        result = coal.CollisionCallBackDefault()
        self._manager.collide(self._body(kind, params, need - ROBOT_RADIUS[kind]), result)
        return not result.data.result.isCollision()

    def clearance(self, kind: str, params, *, cap: float = CLEARANCE_CAP, tol: float = 0.002) -> float:
        """How far the robot's bare body at `params` is from the environment, to `tol` (bisection on `free`;
        the body grows sideways and up, never into the floor), at most `cap`; 0 when it touches."""
        r = ROBOT_RADIUS[kind]
        if self.free(kind, params, need=r + cap):
            return cap
        lo, hi = 0.0, cap
        if not self.free(kind, params, need=r):
            return 0.0
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.free(kind, params, need=r + mid) else (lo, mid)
        return lo

    def swept_free(self, kind: str, a, b, *, need: float | None = None) -> bool:
        """`free` on the whole straight move from `a` to `b`: the body at the midpoint grown by half the move
        contains the body at every point of the way (the bodies are round, so yaw does not matter). Nothing on
        the straight move is missed; a contact may be reported up to half the move early."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        d = 3 if BODIES[kind].shape == "sphere" else 2
        mid = a.copy()
        mid[:d] = 0.5 * (a[:d] + b[:d])
        need = self.required[kind] if need is None else need
        return self.free(kind, mid, need=need + 0.5 * float(np.linalg.norm(b[:d] - a[:d])))
