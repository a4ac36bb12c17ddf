"""The exact collision check of one robot against an occupancy map: the map's voxels as boxes in coal.

`MapWorld` turns the occupied voxel centres of a map into boxes (the voxels a robot can reach, morphologically
closed, runs of adjacent voxels merged into boxes) in a coal broad-phase tree, with the robots that stand still,
and checks one robot whose shape is the project's (ground: a cylinder r = 0.20 m, 0.5 m tall standing on z = 0;
aerial: a sphere r = 0.30 m), grown by the robot's clearance, against them. One tree per robot kind, built the
first time that kind is asked about (so once per map revision), in milliseconds. `planner.plan_path` searches
on this check.

Not Drake's SceneGraphCollisionChecker, which the planner used until session 14: SceneGraph's collision filters
grow as the square of its geometries, so a world of the map's 1,000-2,000 boxes took 1.5-13 s to build, and a
query cost 0.85 ms (the building's closed loop: 192 builds, 281 s; `python bench/planning_world.py` compares the
two). Its semantics are kept: `edge_free` checks configurations every `edge_step` along the segment, endpoints
included, as CheckEdgeCollisionFree does with edge_step_size.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from ..plant.bodies import BODIES

if TYPE_CHECKING:
    from .planner import PlanningStats

KINDS = ("ground", "aerial")
DIM = {"ground": 2, "aerial": 3}  # planned position (x, y) or (x, y, z); yaw is free: both shapes are round
GROUND_RADIUS, GROUND_HEIGHT = BODIES["ground"].radius, BODIES["ground"].height  # m
AERIAL_RADIUS = BODIES["aerial"].radius  # m


# --- voxels -> boxes -------------------------------------------------------------------------------------------

def _merge_along(lo: np.ndarray, hi: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Merge boxes (inclusive integer cell ranges lo..hi, (N, 3)) that touch along `axis` and share their extent
    on the other two axes. Boxes must not overlap (true of voxels and of every merge of them)."""
    other = [a for a in range(3) if a != axis]
    key = np.concatenate([lo[:, other], hi[:, other]], axis=1)
    order = np.lexsort((lo[:, axis],) + tuple(key[:, c] for c in reversed(range(4))))
    lo, hi, key = lo[order], hi[order], key[order]
    new = np.ones(len(lo), dtype=bool)
    new[1:] = np.any(key[1:] != key[:-1], axis=1) | (lo[1:, axis] != hi[:-1, axis] + 1)
    starts = np.flatnonzero(new)
    lo_m, hi_m = lo[starts].copy(), hi[starts].copy()
    hi_m[:, axis] = np.maximum.reduceat(hi[:, axis], starts)
    return lo_m, hi_m


def merge_voxels(ijk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy box cover of a set of voxels: (K, 3) integer cell indices -> (lo, hi), (M, 3) inclusive index
    ranges of M ≤ K disjoint boxes whose union is exactly the voxel set. Runs are merged along one axis, then
    the next, then the last; of the six axis orders the one giving the fewest boxes wins."""
    ijk = np.unique(np.asarray(ijk, dtype=np.int64).reshape(-1, 3), axis=0)
    best = None
    for order in itertools.permutations(range(3)):
        lo, hi = ijk, ijk.copy()
        for axis in order:
            lo, hi = _merge_along(lo, hi, axis)
        if best is None or len(lo) < len(best[0]):
            best = (lo, hi)
    return best


def close_voxels(ijk: np.ndarray, r: int = 1) -> np.ndarray:
    """Morphological closing of a voxel set by a (2r+1)³ cube -> (K', 3) cell indices, a superset of ijk.

    It fills the empty cells that no empty (2r+1)³ block around them contains: holes, gaps narrower than
    2r+1 voxels, the hollow inside of a surface shell, a face voxelised on two layers. Free space only shrinks,
    and only where it is narrower than 2r+1 voxels or in concave corners, by up to r voxels."""
    ijk = np.unique(np.asarray(ijk, dtype=np.int64).reshape(-1, 3), axis=0)
    if r <= 0 or len(ijk) == 0:
        return ijk
    origin = ijk.min(axis=0) - r - 1  # padding: erosion treats outside the array as empty
    grid = np.zeros(ijk.max(axis=0) - origin + r + 2, dtype=bool)
    grid[tuple((ijk - origin).T)] = True
    grid |= ndimage.binary_closing(grid, structure=np.ones((2 * r + 1,) * 3, dtype=bool))
    return np.argwhere(grid) + origin


def drop_isolated_voxels(ijk: np.ndarray) -> np.ndarray:
    """The voxels (K', 3) of ijk that have at least one occupied voxel among their 26 neighbours."""
    ijk = np.unique(np.asarray(ijk, dtype=np.int64).reshape(-1, 3), axis=0)
    if len(ijk) == 0:
        return ijk
    origin = ijk.min(axis=0) - 1
    grid = np.zeros(ijk.max(axis=0) - origin + 2, dtype=np.int32)
    grid[tuple((ijk - origin).T)] = 1
    count = ndimage.convolve(grid, np.ones((3, 3, 3), dtype=np.int32), mode="constant")
    return ijk[count[tuple((ijk - origin).T)] > 1]


def voxel_boxes(occupied_W: np.ndarray, resolution: float, *, close: int = 0,
                drop_isolated: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Voxel centres (K, 3) -> merged boxes as (centres p_WB (M, 3), sizes (M, 3)), in metres. Before merging,
    drop_isolated removes voxels without an occupied neighbour (drop_isolated_voxels) and close > 0 closes the
    set (close_voxels with r = close).

    Cells are indexed relative to the first centre, so any grid origin (OctoMap's or another) is kept."""
    occupied_W = np.asarray(occupied_W, dtype=float).reshape(-1, 3)
    if len(occupied_W) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    p0 = occupied_W[0]
    ijk = np.round((occupied_W - p0) / resolution).astype(np.int64)
    if drop_isolated:
        ijk = drop_isolated_voxels(ijk)
    lo, hi = merge_voxels(close_voxels(ijk, close))
    return p0 + 0.5 * (lo + hi) * resolution, (hi - lo + 1) * resolution


# --- the planning world ----------------------------------------------------------------------------------------

@dataclass
class _KindWorld:
    manager: object  # coal DynamicAABBTreeCollisionManager of the map's boxes and the standing robots
    objects: list  # their coal CollisionObjects (the manager holds pointers: kept alive here)
    boxes: int
    padding: float
    grown: dict = field(default_factory=dict)  # (padding, sweep) m -> (the robot's CollisionObject, its offset)


def grown_robot(kind: str, padding: float, sweep: float = 0.0):
    """The robot's planning shape grown by `padding` m on every side and by `sweep` m more sideways (a ground
    robot moves in the plane), as a coal object, and where its centre sits above the planned position (ground:
    a cylinder on z = 0; aerial: a sphere about the position). A grown cylinder holds the cylinder's Minkowski
    sum with a ball of that radius, so the check is conservative."""
    import coal
    if kind == "ground":
        shape = coal.Cylinder(GROUND_RADIUS + padding + sweep, GROUND_HEIGHT + 2 * padding)
        offset = np.array([0.0, 0.0, 0.5 * GROUND_HEIGHT])
    else:
        shape, offset = coal.Sphere(AERIAL_RADIUS + padding + sweep), np.zeros(3)
    return coal.CollisionObject(shape, coal.Transform3s(np.eye(3), np.zeros(3))), offset


class MapWorld:
    """The planning world of one map revision: occupied voxels as boxes, one exact check per robot kind.

    occupied_W: (K, 3) voxel centres in W; resolution: voxel edge, m; bounds_lo / bounds_hi: (3,) box the robots'
    reference points must stay in (ground: x, y only); floor_z: height of the floor layer's centres: voxels with
    z < floor_z + resolution / 2 are the floor the ground robots drive on and are ignored for them (kept for aerial
    robots). clearance: the distance per kind (a float for both) the robot keeps from the map, m; plan_path may
    change it up to max_clearance.

    Each kind's world keeps the voxels its robot can come within max_clearance + resolution of (bounds grown by
    the robot's shape; a ground robot's height), closes them (close_voxels, r = close; r = 1 fills gaps of ≤ 2
    voxels, 0.2 m, narrower than any robot) and merges them into boxes. drop_isolated=True removes voxels with
    no occupied neighbour (sensor speckle; a real object smaller than a voxel with them).
    bodies: other robots standing still, as exact shapes: (kind, p (3,) reference point as in deconflict, grow);
    a ground robot's cylinder and an aerial robot's sphere, grown (radius and height) by `grow` m, or by
    grow[moving kind] when it is a dict (the moving robot's clearance pads them further).
    """

    def __init__(self, occupied_W, resolution: float, *, bounds_lo, bounds_hi, floor_z: float = 0.05,
                 clearance: float | dict = 0.1, max_clearance: float = 0.5, close: int = 1,
                 drop_isolated: bool = False, edge_step: float | None = None, bodies=()):
        self.occupied_W = np.asarray(occupied_W, dtype=float).reshape(-1, 3)
        self.bodies = [(kind, np.asarray(p, float).reshape(3), grow) for kind, p, grow in bodies]
        self.resolution = float(resolution)
        self.bounds_lo = np.asarray(bounds_lo, dtype=float)
        self.bounds_hi = np.asarray(bounds_hi, dtype=float)
        self.floor_z = float(floor_z)
        self.clearance = {k: float(clearance[k] if isinstance(clearance, dict) else clearance) for k in KINDS}
        self.max_clearance = float(max_clearance)
        self.close = int(close)
        self.drop_isolated = bool(drop_isolated)
        # half a voxel: a robot (≥ 0.4 m across) cannot step over a one-voxel wall between two checks
        self.edge_step = float(edge_step if edge_step is not None else 0.5 * self.resolution)
        self.build_s: dict[str, float] = {}  # kind -> seconds to build its world
        self.last_stats: PlanningStats | None = None
        self._worlds: dict[str, _KindWorld] = {}
        for kind in KINDS:
            self._check_clearance(self.clearance[kind])

    def _check_clearance(self, clearance: float) -> None:
        if not 0 <= clearance <= self.max_clearance:
            raise ValueError(f"clearance {clearance} m outside [0, max_clearance = {self.max_clearance}] m")

    def relevant_voxels(self, kind: str) -> np.ndarray:
        """The voxel centres (K', 3) this kind's robot can come within max_clearance + resolution of."""
        occ = self.occupied_W
        reach = self.max_clearance + self.resolution
        if kind == "ground":  # the floor layer is driven on; nothing above the cylinder's reach matters
            # keep the layer just above the floor's (centres at floor_z + resolution, give or take rounding):
            # rubble 0.1-0.2 m tall lives there, and a wheeled base cannot climb it
            r, z_lo, z_hi = GROUND_RADIUS, self.floor_z + 0.5 * self.resolution, GROUND_HEIGHT + reach
        else:
            r, z_lo, z_hi = AERIAL_RADIUS, self.bounds_lo[2] - AERIAL_RADIUS - reach, \
                self.bounds_hi[2] + AERIAL_RADIUS + reach
        lo = np.array([self.bounds_lo[0] - r - reach, self.bounds_lo[1] - r - reach, z_lo])
        hi = np.array([self.bounds_hi[0] + r + reach, self.bounds_hi[1] + r + reach, z_hi])
        return occ[np.all((occ >= lo) & (occ <= hi), axis=1)]

    def _world(self, kind: str) -> _KindWorld:
        if kind not in DIM:
            raise ValueError(f"unknown robot kind {kind!r} (known: {', '.join(KINDS)})")
        if kind not in self._worlds:
            t = time.perf_counter()
            self._worlds[kind] = self._build(kind)
            self.build_s[kind] = time.perf_counter() - t
        return self._worlds[kind]

    def _build(self, kind: str) -> _KindWorld:
        import coal
        # 1. the voxels this kind can reach (ground robots drive on the floor layer: not an obstacle for them)
        p_WB, sizes = voxel_boxes(self.relevant_voxels(kind), self.resolution, close=self.close,
                                  drop_isolated=self.drop_isolated)
        I3 = np.eye(3)
        objects = [coal.CollisionObject(coal.Box(*s), coal.Transform3s(I3, p)) for p, s in zip(p_WB, sizes)]
        # 2. the robots standing still, exact (grown for the moving robot's kind)
        for other, p, grow in self.bodies:
            grow = float(grow[kind] if isinstance(grow, dict) else grow)
            if other == "ground":
                h = GROUND_HEIGHT + grow
                objects.append(coal.CollisionObject(coal.Cylinder(GROUND_RADIUS + grow, h),
                                                    coal.Transform3s(I3, np.array([p[0], p[1], h / 2]))))
            else:
                objects.append(coal.CollisionObject(coal.Sphere(AERIAL_RADIUS + grow), coal.Transform3s(I3, p)))
        manager = coal.DynamicAABBTreeCollisionManager()
        for o in objects:
            o.computeAABB()
            manager.registerObject(o)
        manager.setup()
        return _KindWorld(manager, objects, len(p_WB), self.clearance[kind])

    def _set_clearance(self, kind: str, clearance: float) -> None:
        self._check_clearance(clearance)
        w = self._world(kind)
        if clearance != w.padding:
            w.padding = float(clearance)
            self.clearance[kind] = float(clearance)

    def num_boxes(self, kind: str) -> int:
        """How many merged boxes stand for the map in this kind's world."""
        return self._world(kind).boxes

    def free(self, kind: str, q) -> bool:
        """Whether the robot at q ((x, y[, yaw]) or (x, y, z[, yaw])) keeps its clearance from the map."""
        return bool(self.free_many(kind, np.asarray(q, dtype=float)[None])[0])

    def free_many(self, kind: str, Q) -> np.ndarray:
        """free() for each row of Q (N, ≥ d) -> (N,) bool."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        return np.array([self._free(kind, q) for q in Q], dtype=bool)

    def _free(self, kind: str, q, grow: float = 0.0) -> bool:
        """The robot at q, grown by its clearance (and `grow` m more sideways), touches nothing of this world."""
        import coal
        w = self._world(kind)
        key = (round(w.padding, 9), round(grow, 9))
        if key not in w.grown:
            if len(w.grown) >= 64:
                w.grown.clear()
            w.grown[key] = grown_robot(kind, w.padding, grow)
        body, offset = w.grown[key]
        p = offset.copy()
        p[:DIM[kind]] += q[:DIM[kind]]
        body.setTransform(coal.Transform3s(np.eye(3), p))
        body.computeAABB()
        hit = coal.CollisionCallBackDefault()
        w.manager.collide(body, hit)
        return not hit.data.result.isCollision()

    def edges_free(self, kind: str, A, B) -> np.ndarray:
        """Whether each straight segment A[i] -> B[i] (positions) is collision-free -> (N,) bool (`edge_free`)."""
        A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
        return np.array([self.edge_free(kind, a, b) for a, b in zip(A, B)], dtype=bool)

    def edge_free(self, kind: str, a, b) -> bool:
        """The straight move a -> b is free. A piece of length L is free when the robot at its midpoint, grown by
        L / 2 (rounded up to a quarter of `edge_step`), is: that body holds the robot at every point of the
        piece (both shapes are round and the move is straight). A piece that fails is halved; one no longer
        than `edge_step` is checked at its ends, as Drake's CheckEdgeCollisionFree checks every edge_step. So
        an open edge costs one check, and no edge is called free that the sampled check would call blocked."""
        d, q = DIM[kind], 0.25 * self.edge_step
        pieces = [(np.asarray(a, float)[:d], np.asarray(b, float)[:d])]
        while pieces:
            a, b = pieces.pop()
            length = float(np.linalg.norm(b - a))
            if length <= self.edge_step:
                if not (self._free(kind, a) and self._free(kind, b)):
                    return False
                continue
            mid = 0.5 * (a + b)
            if not self._free(kind, mid, grow=q * math.ceil(0.5 * length / q)):
                pieces += [(a, mid), (mid, b)]
        return True
