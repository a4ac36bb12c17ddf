"""Collision-free paths through an occupancy map: an exact check on the map's boxes (coal) + a PRM + Dijkstra.

`MapWorld` turns the occupied voxel centres of a map into boxes (the voxels a robot can reach, morphologically
closed, runs of adjacent voxels merged into boxes) in a coal broad-phase tree, with the robots that stand still,
and checks one robot whose shape is the project's (ground: a cylinder r = 0.20 m, 0.5 m tall standing on z = 0;
aerial: a sphere r = 0.30 m), grown by the robot's clearance, against them. One tree per robot kind, built the
first time that kind is asked about (so once per map revision), in milliseconds.

Not Drake's SceneGraphCollisionChecker, which this module used until session 14: SceneGraph's collision filters
grow as the square of its geometries, so a world of the map's 1,000-2,000 boxes took 1.5-13 s to build, and a
query cost 0.85 ms (the building's closed loop: 192 builds, 281 s; `python bench/planning_world.py` compares the
two). Its semantics are kept: `edge_free` checks configurations every `edge_step` along the segment, endpoints
included, as CheckEdgeCollisionFree does with edge_step_size.

`plan_path` is a probabilistic roadmap (Kavraki et al. 1996) on that check: uniform samples in the map's
bounds, k-nearest-neighbour edges checked, Dijkstra (scipy.sparse.csgraph) from start to goal, then shortcut
smoothing (greedy vertex shortcuts, then random shortcuts between points along the path).
"""
from __future__ import annotations

import itertools
import math
import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from ..plant.bodies import BODIES

_log = logging.getLogger(__name__)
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
class PlanningStats:
    """What one `plan_path` call did and how long each part took (seconds)."""

    build_s: float = 0.0  # building this kind's world (0 when it was already built)
    sample_s: float = 0.0  # drawing and checking PRM nodes
    connect_s: float = 0.0  # checking PRM edges
    search_s: float = 0.0  # Dijkstra
    smooth_s: float = 0.0  # shortcutting
    total_s: float = 0.0
    nodes: int = 0  # collision-free roadmap nodes (with start and goal)
    edges: int = 0  # collision-free roadmap edges
    escape_m: float = 0.0  # how far the start was pushed out of collision (0: it was free)
    result: str = ""  # "direct", "roadmap", "lattice", "goal in collision", "start stuck", "no path"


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


# --- planning --------------------------------------------------------------------------------------------------

def _directions(d: int) -> np.ndarray:
    """Unit directions to look for a way out of collision: 16 in the plane, or 16 per ring at 5 elevations."""
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)
    if d == 2:
        return ring
    dirs = [np.array([[0, 0, 1.0], [0, 0, -1.0]])]
    for el in np.radians([0, 35, -35, 65, -65]):
        dirs.append(np.column_stack([ring * np.cos(el), np.full(16, np.sin(el))]))
    return np.concatenate(dirs)


def escape_collision(world: MapWorld, kind: str, p, *, max_escape: float) -> np.ndarray | None:
    """The nearest free position to p on rings (spheres) of growing radius, step = world.edge_step, up to
    max_escape; None when there is none. Deterministic (fixed directions, the first free one wins)."""
    dirs = _directions(len(p))
    for r in np.arange(world.edge_step, max_escape + 1e-9, world.edge_step):
        cand = p + r * dirs
        ok = world.free_many(kind, cand)
        if ok.any():
            return cand[np.argmax(ok)]
    return None


def _sample_box(rng, lo, hi, n) -> np.ndarray:
    return lo + (hi - lo) * rng.random((n, len(lo)))


def shortcut(world: MapWorld, kind: str, path: list[np.ndarray], *, rng, iterations: int = 60) -> list[np.ndarray]:
    """Shorten a collision-free polyline: greedy vertex shortcuts (from each vertex jump to the farthest one in
    straight-line sight), `iterations` random shortcuts between two points drawn by arc length, greedy again."""
    P = [np.asarray(p, dtype=float) for p in path]
    P = _greedy_shortcut(world, kind, P)
    # 2. random shortcuts between points on two different segments
    for _ in range(iterations):
        if len(P) < 3:
            break
        seg = np.linalg.norm(np.diff(np.array(P), axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s1, s2 = np.sort(rng.random(2) * cum[-1])
        i1 = min(np.searchsorted(cum, s1, side="right") - 1, len(seg) - 1)
        i2 = min(np.searchsorted(cum, s2, side="right") - 1, len(seg) - 1)
        if i1 == i2:
            continue
        a = P[i1] + (s1 - cum[i1]) / max(seg[i1], 1e-12) * (P[i1 + 1] - P[i1])
        b = P[i2] + (s2 - cum[i2]) / max(seg[i2], 1e-12) * (P[i2 + 1] - P[i2])
        if world.edge_free(kind, a, b):
            P = P[:i1 + 1] + [a, b] + P[i2 + 1:]
    # 3. greedy again: random shortcuts leave pairs of close vertices that a straight line can now skip
    return _drop_degenerate(_greedy_shortcut(world, kind, P))


def _greedy_shortcut(world: MapWorld, kind: str, P: list[np.ndarray]) -> list[np.ndarray]:
    """From each vertex jump to the farthest later vertex it sees in a straight collision-free line."""
    out, i = [P[0]], 0
    while i < len(P) - 1:
        j = len(P) - 1
        while j > i + 1 and not world.edge_free(kind, P[i], P[j]):
            j -= 1
        out.append(P[j])
        i = j
    return out


def _drop_degenerate(P: list[np.ndarray], tol: float = 1e-6) -> list[np.ndarray]:
    """Remove repeated vertices and vertices in the middle of a straight run."""
    out = [P[0]]
    for p in P[1:]:
        if np.linalg.norm(p - out[-1]) > tol:
            out.append(p)
    k = 1
    while k < len(out) - 1:
        u, v = out[k] - out[k - 1], out[k + 1] - out[k]
        if np.linalg.norm(u) * np.linalg.norm(v) - float(u @ v) < tol * tol:  # collinear, same direction
            del out[k]
        else:
            k += 1
    return out


def lattice_path(world: MapWorld, kind: str, start, goal, lo, hi, h: float) -> list[np.ndarray] | None:
    """The shortest path on a lattice of spacing h over [lo, hi] (the plane: ground robots), or None: nodes the
    map check finds free, 8-connected edges it finds free, start and goal joined to the free nodes of their
    cells' corners and neighbours, Dijkstra. Resolution-complete: a path of free lattice edges is found
    whenever one exists."""
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, h), np.arange(lo[1], hi[1] + 1e-9, h)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
    free = world.free_many(kind, grid.reshape(-1, 2)).reshape(grid.shape[:2])
    index = np.full(free.shape, -1)
    index[free] = np.arange(2, 2 + free.sum())  # 0 = start, 1 = goal
    nodes = np.concatenate([np.stack([start, goal]), grid[free]])
    pairs = []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -di):free.shape[0] - max(0, di), max(0, -dj):free.shape[1] - max(0, dj)]
        b = index[max(0, di):free.shape[0] + min(0, di), max(0, dj):free.shape[1] + min(0, dj)]
        both = (a >= 0) & (b >= 0)
        pairs.append(np.stack([a[both], b[both]], axis=1))
    tree = cKDTree(nodes[2:])
    for end in (0, 1):  # start and goal to the lattice nodes around them
        near = tree.query_ball_point(nodes[end], 1.5 * h)
        pairs.append(np.stack([np.full(len(near), end), np.asarray(near, int) + 2], axis=1).reshape(-1, 2))
    pairs = np.concatenate(pairs)
    pairs = pairs[world.edges_free(kind, nodes[pairs[:, 0]], nodes[pairs[:, 1]])]
    w = np.linalg.norm(nodes[pairs[:, 0]] - nodes[pairs[:, 1]], axis=1)
    G = coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(len(nodes), len(nodes))).tocsr()
    dist, pred = dijkstra(G, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    path = [1]
    while path[-1] != 0:
        path.append(pred[path[-1]])
    return [nodes[i] for i in reversed(path)]


def plan_path(world: MapWorld, kind: str, q_start, q_goal, *, clearance: float, rng: np.random.Generator,
              samples: int | None = None, k: int | None = None, rounds: int = 4, timeout_s: float = 10.0,
              z_bounds=None, max_escape: float = 0.5, smooth_iterations: int = 60,
              stats: PlanningStats | None = None) -> list[np.ndarray] | None:
    """A collision-free polyline of positions ((x, y) ground, (x, y, z) aerial) from q_start to q_goal, or None.

    Probabilistic roadmap on the world's exact check (the robot grown by clearance): `samples` uniform
    nodes in the bounds (aerial z in z_bounds ∩ bounds), each joined to its k nearest neighbours by checked
    straight edges, Dijkstra from start to goal; when start and goal are not connected, another batch of twice
    as many nodes is added, up to `rounds` batches or `timeout_s`. For a ground robot the roadmap's failure is
    not the answer: `lattice_path` at the map's resolution decides (a narrow gap the samples missed). The path
    found is shortcut (see `shortcut`).

    A start in collision on the map (sensor noise, or a robot parked closer than its clearance) is left along the
    shortest straight move to a free position (`escape_collision`, ≤ max_escape): that first segment is the only
    one not checked, and the smoothing keeps it. A goal in collision, or a start with no free position within
    max_escape, gives None. Never raises for an unreachable goal. Deterministic given rng.
    Timings and counts go to `stats` (if given) and `world.last_stats`.
    """
    t_start = time.perf_counter()
    st = stats if stats is not None else PlanningStats()
    world.last_stats = st
    d = DIM[kind]
    built = kind in world._worlds
    world._set_clearance(kind, clearance)
    st.build_s = 0.0 if built else world.build_s[kind]
    samples = samples or (600 if d == 2 else 1500)
    k = k or (10 if d == 2 else 14)
    lo, hi = world.bounds_lo[:d].copy(), world.bounds_hi[:d].copy()
    if d == 3 and z_bounds is not None:
        lo[2], hi[2] = max(lo[2], z_bounds[0]), min(hi[2], z_bounds[1])
    start = np.asarray(q_start, dtype=float)[:d]
    goal = np.asarray(q_goal, dtype=float)[:d]

    def done(path, result):
        st.result = result
        st.total_s = time.perf_counter() - t_start
        return path

    # 1. goal must be free; a start in collision is pushed out along the shortest straight move
    t = time.perf_counter()
    ok_start, ok_goal = world.free_many(kind, np.stack([start, goal]))
    st.sample_s += time.perf_counter() - t
    if not ok_goal:
        return done(None, "goal in collision")
    prefix = [start]
    if not ok_start:
        exit_p = escape_collision(world, kind, start, max_escape=max_escape)
        if exit_p is None:
            return done(None, "start stuck")
        st.escape_m = float(np.linalg.norm(exit_p - start))
        prefix, start = [start, exit_p], exit_p

    # 2. in plain sight: no roadmap needed
    t = time.perf_counter()
    if world.edge_free(kind, start, goal):
        st.connect_s += time.perf_counter() - t
        return done(_drop_degenerate(prefix + [goal]), "direct")
    st.connect_s += time.perf_counter() - t

    # 3. roadmap: nodes 0 = start, 1 = goal, then free samples; edges grow batch by batch
    nodes = np.stack([start, goal])
    edges = np.zeros((0, 2), dtype=np.int64)
    batch = samples
    path_idx, via = None, "roadmap"
    for _ in range(rounds):
        t = time.perf_counter()
        cand = _sample_box(rng, lo, hi, batch)
        cand = cand[world.free_many(kind, cand)]
        n_old = len(nodes)
        nodes = np.concatenate([nodes, cand])
        st.sample_s += time.perf_counter() - t
        t = time.perf_counter()
        # new edges: every new node (and, in the first batch, start and goal) to its k nearest nodes
        first_new = 0 if n_old == 2 else n_old
        _, nbr = cKDTree(nodes).query(nodes[first_new:], k=min(k + 1, len(nodes)))
        nbr = np.atleast_2d(nbr)
        src = np.repeat(np.arange(first_new, len(nodes)), nbr.shape[1])
        pairs = np.sort(np.stack([src, nbr.ravel()], axis=1), axis=1)
        pairs = np.unique(pairs[pairs[:, 0] != pairs[:, 1]], axis=0)
        ok = world.edges_free(kind, nodes[pairs[:, 0]], nodes[pairs[:, 1]])
        edges = np.concatenate([edges, pairs[ok]])
        st.connect_s += time.perf_counter() - t
        t = time.perf_counter()
        w = np.linalg.norm(nodes[edges[:, 0]] - nodes[edges[:, 1]], axis=1)
        G = coo_matrix((w, (edges[:, 0], edges[:, 1])), shape=(len(nodes), len(nodes))).tocsr()
        _, labels = connected_components(G, directed=False)
        if labels[0] == labels[1]:
            _, pred = dijkstra(G, directed=False, indices=0, return_predecessors=True)
            path_idx = [1]
            while path_idx[-1] != 0:
                path_idx.append(pred[path_idx[-1]])
            path_idx.reverse()
        st.search_s += time.perf_counter() - t
        st.nodes, st.edges = len(nodes), len(edges)
        if path_idx is not None or time.perf_counter() - t_start > timeout_s:
            break
        batch *= 2
    if path_idx is None and d == 2:  # the roadmap may miss a narrow gap; the lattice does not
        t = time.perf_counter()
        lattice = lattice_path(world, kind, start, goal, lo, hi, world.resolution)
        st.search_s += time.perf_counter() - t
        if lattice is None:
            return done(None, "no path")
        nodes, path_idx = np.array(lattice), list(range(len(lattice)))
        via = "lattice"
    if path_idx is None:
        return done(None, "no path")

    # 4. smoothing; the escape segment (if any) stays as it is
    t = time.perf_counter()
    path = shortcut(world, kind, [nodes[i] for i in path_idx], rng=rng, iterations=smooth_iterations)
    st.smooth_s = time.perf_counter() - t
    return done(_drop_degenerate(prefix[:-1] + path), via)
