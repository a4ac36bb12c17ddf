"""Collision-free paths through an occupancy map: a PRM + Dijkstra on the map's exact check (`collision`).

`plan_path` is a probabilistic roadmap (Kavraki et al. 1996) on `MapWorld`'s check: uniform samples in the map's
bounds, k-nearest-neighbour edges checked, Dijkstra (scipy.sparse.csgraph) from start to goal, then shortcut
smoothing (greedy vertex shortcuts, then random shortcuts between points along the path). Ground robots fall
back to `lattice_path`, resolution-complete, when the roadmap finds nothing.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from .collision import DIM, MapWorld

_log = logging.getLogger(__name__)


# --- planning --------------------------------------------------------------------------------------------------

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
