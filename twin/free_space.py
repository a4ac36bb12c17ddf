"""The free space of a scene as a user meets it: where its floor is, where each robot kind fits, and what is
wrong with the starts a scenario gives (all of them at once, each with the way out).

Ground robots stand on z = 0 (`models/robots`), so a scene whose floor is elsewhere (a raised slab, an OBJ
whose floor is a few centimetres up) must be moved; `floor_height` finds that floor from the mesh alone.
"""
from __future__ import annotations

import math

import numpy as np

from .placement.visibility import cast_rays
from .plant.bodies import BODIES
from .typed_yaml import ConfigError

HORIZONTAL_COS = 0.98  # a triangle whose normal is within 11° of vertical is part of a horizontal surface
FLOOR_SHARE = 0.25  # the floor: the lowest level holding at least this share of the largest level's area
LEVEL_BIN_M = 0.01  # heights are binned to 1 cm ...
LEVEL_SPREAD_M = 0.03  # ... and neighbouring bins merge into one level up to 3 cm deep (a scanned floor's noise)
FREE_SPACE_STEP_M = 0.1  # the free-space grid (`auto` bounds and starts, the picture)
AERIAL_START_Z = 1.0  # m: where `starts: auto` puts a drone, within its z_bounds


def horizontal_triangles(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indices into F, areas, centroid heights) of the near-horizontal triangles (`HORIZONTAL_COS`), either
    facing (meshes do not agree on winding)."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, c - a)
    area2 = np.linalg.norm(n, axis=1)
    flat = np.flatnonzero((area2 > 0) & (np.abs(n[:, 2]) >= HORIZONTAL_COS * np.maximum(area2, 1e-300)))
    return flat, 0.5 * area2[flat], (a[flat, 2] + b[flat, 2] + c[flat, 2]) / 3


def level_labels(z: np.ndarray) -> np.ndarray:
    """(N,) level of each height z (N,), numbered from the lowest: 1 cm bins (`LEVEL_BIN_M`), a run of
    neighbouring occupied bins merged into one level while it stays within `LEVEL_SPREAD_M` (a noisy floor
    spread over several bins is one level; a ramp is cut into levels of that depth)."""
    bins, inverse = np.unique(np.round(z / LEVEL_BIN_M).astype(np.int64), return_inverse=True)
    level, start = np.zeros(len(bins), np.int64), 0  # `start`: the current level's lowest bin
    for i in range(1, len(bins)):
        merge = bins[i] - bins[i - 1] <= 1 and (bins[i] - bins[start]) * LEVEL_BIN_M <= LEVEL_SPREAD_M + 1e-9
        level[i] = level[i - 1] + (not merge)
        start = start if merge else i
    return level[inverse]


def horizontal_levels(V: np.ndarray, F: np.ndarray, tris=None) -> tuple[np.ndarray, np.ndarray]:
    """(heights, areas): the area of the near-horizontal triangles (`horizontal_triangles`, or `tris` as it
    returns them) in each level (`level_labels`), and the level's area-weighted height; lowest level first."""
    _, area, z = tris if tris is not None else horizontal_triangles(V, F)
    label = level_labels(z)
    areas = np.bincount(label, weights=area)
    return np.bincount(label, weights=area * z) / areas, areas  # each level's mean height


def standable(scene, V, F, height: float, *, n: int = 64, tris=None) -> bool:
    """Is the horizontal level at `height` something to stand on: above most of its area (n points), is there
    room for the ground robot's body (`BODIES`), as there is over a floor and not over a slab's underside?"""
    flat, area, z = tris if tris is not None else horizontal_triangles(V, F)
    on = np.abs(z - height) <= LEVEL_SPREAD_M
    if not on.any():
        return False
    rng = np.random.default_rng(0)
    tri = rng.choice(flat[on], size=n, p=area[on] / area[on].sum())
    a, b, c = V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]]
    u = rng.random((n, 2))
    u = np.where(u.sum(axis=1, keepdims=True) > 1, 1 - u, u)  # uniform on each triangle
    p_W = a + u[:, :1] * (b - a) + u[:, 1:] * (c - a)
    p_W[:, 2] += 0.01  # just above the surface at that point (a noisy level is not flat)
    t, _, _ = cast_rays(scene, p_W, np.tile([0.0, 0.0, 1.0], (n, 1)))
    return bool(np.mean(t > BODIES["ground"].height) >= 0.5)


def floor_height(scene, V: np.ndarray, F: np.ndarray, *, below: float | None = None) -> float | None:
    """The floor's height: the lowest horizontal level with room to stand above it (`standable`) that holds at
    least FLOOR_SHARE of the largest such level's area (a ceiling or a roof may be as large, and is higher;
    rubble and table tops are smaller). With `below`, only the levels under that height count. None if there
    is no such level."""
    tris = horizontal_triangles(V, F)  # once, for every level tried
    heights, areas = horizontal_levels(V, F, tris)
    keep = np.ones(len(heights), bool) if below is None else heights < below
    big = keep & (areas >= FLOOR_SHARE * areas[keep].max()) if keep.any() else keep
    levels = [(h, s) for h, s in zip(heights[big], areas[big]) if standable(scene, V, F, h, tris=tris)]
    if not levels:
        return None
    largest = max(s for _, s in levels)
    return float(next(h for h, s in levels if s >= FLOOR_SHARE * largest))


FLOOR_SEARCH_M = 3.0  # the floor is looked for within this of the scene's lowest point (not a roof or a deck)
FLOOR_MOVE_M = 0.005  # a floor this far from z = 0 or nearer is at z = 0


def scene_floor(scene, V, F) -> float | None:
    """The scene's floor (`floor_height`), looked for in its bottom FLOOR_SEARCH_M."""
    return floor_height(scene, V, F, below=float(V[:, 2].min()) + FLOOR_SEARCH_M)


def floor_advice(floor: float | None) -> str:
    """What to do about a floor that is not at z = 0 ("" when it is, or when there is none)."""
    if floor is None or abs(floor) <= FLOOR_MOVE_M:
        return ""
    return (f"the scene's floor is at z = {floor:.3f}, and ground robots stand on z = 0: move the model by "
            f"{-floor:+.3f} m in z (environment.models[].xyz), with the region and the virtual camera, or write "
            "the scenario with `twin init`")


def nearest_free(free, kind: str, params, *, step: float = 0.1, reach: float = 3.0, lower=None, upper=None):
    """The free pose nearest `params` in the plane (the same height and yaw), on rings `step` apart out to
    `reach` m, within [lower, upper] in x and y when given; None if there is none. `free(kind, params)` is the
    exact check (`ClearanceChecker.free`)."""
    q = np.asarray(params, float)
    for r in np.arange(step, reach + 1e-9, step):
        for a in np.linspace(0, 2 * math.pi, max(8, int(2 * math.pi * r / step)), endpoint=False):
            p = q.copy()
            p[:2] += r * np.array([math.cos(a), math.sin(a)])
            if lower is not None and (np.any(p[:2] < lower[:2]) or np.any(p[:2] > upper[:2])):
                continue
            if free(kind, p):
                return p
    return None


def free_space_grid(free, kind: str, lower, upper, z: float | None = None, *, step: float = FREE_SPACE_STEP_M):
    """(xs, ys, mask): where a robot of `kind` fits on a grid over its xy bounds (ground robots on the floor,
    aerial ones at height z), by the exact check `free(kind, params)`."""
    xs = np.arange(lower[0], upper[0] + 1e-9, step)
    ys = np.arange(lower[1], upper[1] + 1e-9, step)
    mask = np.zeros((len(ys), len(xs)), bool)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            mask[i, j] = free(kind, np.array([x, y, 0.0]) if kind == "ground" else np.array([x, y, z, 0.0]))
    return xs, ys, mask


def auto_xy_bounds(free, kind: str, lo, hi, z: float | None = None) -> list[list[float]] | None:
    """`xy_bounds: auto`: the bounding rectangle of where a robot of `kind` fits (`free_space_grid` over the
    scene's extent lo-hi, aerial robots at height z), or None if it fits nowhere."""
    xs, ys, mask = free_space_grid(free, kind, lo, hi, z)
    if not mask.any():
        return None
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return [[round(float(xs[cols[0]]), 2), round(float(ys[rows[0]]), 2)],
            [round(float(xs[cols[-1]]), 2), round(float(ys[rows[-1]]), 2)]]


def auto_starts(free, kind: str, count: int, lower, upper, X_WV, taken: list, apart: float,
                z: float | None = None) -> list[list[float]]:
    """`starts: auto`: `count` free starts for robots of `kind` in the xy bounds [lower, upper], nearest the
    virtual camera s_v (pose X_WV) first, but behind it and at least a metre from it (the explorer goes to s_v,
    and the layout wants the places between s_v and what it sees), each facing s_v, and at least `apart` m
    (body to body) from every start in `taken` ((kind, params) pairs, extended)."""
    from .motion.deconflict import robot_distance
    if count <= 0:
        return []
    p_WV, z_V = X_WV[:3, 3], X_WV[:3, 2]
    xs, ys, mask = free_space_grid(free, kind, lower, upper, z, step=2 * FREE_SPACE_STEP_M)
    cells = [(x, y) for i, y in enumerate(ys) for j, x in enumerate(xs) if mask[i, j]]

    def order(c):
        d = math.hypot(c[0] - p_WV[0], c[1] - p_WV[1])
        return (c[0] - p_WV[0]) * z_V[0] + (c[1] - p_WV[1]) * z_V[1] > 0, d < 1.0, d  # behind s_v first

    cells.sort(key=order)
    out = []
    for x, y in cells:
        yaw = math.degrees(math.atan2(p_WV[1] - y, p_WV[0] - x)) % 360
        start = [x, y, yaw] if kind == "ground" else [x, y, z, yaw]
        q = np.array(start[:-1] + [math.radians(yaw)])
        if all(robot_distance(kind, q, k, p) >= apart for k, p in taken):
            out.append([round(float(v), 2) for v in start])
            taken.append((kind, q))
            if len(out) == count:
                break
    return out


def resolve_auto(scenario, free, V, X_WV, *, file) -> list[ConfigError]:
    """Put the free space's values in place of `xy_bounds: auto` and `starts: auto` in the scenario's fleet;
    the problems where there is no room."""
    problems, taken = [], []
    apart = scenario.mission.robot_margin + max(r.clearance for r in scenario.fleet)
    for spec in scenario.fleet:
        if isinstance(spec.starts, list):
            taken += [(spec.type, start_params(spec, j)) for j in range(len(spec.starts))]
    lo, hi = V.min(axis=0), V.max(axis=0)
    for i, spec in enumerate(scenario.fleet):
        z = None if spec.type == "ground" else float(np.clip(AERIAL_START_Z, *spec.z_bounds))
        if spec.xy_bounds == "auto":
            spec.xy_bounds = auto_xy_bounds(free, spec.type, lo, hi, z) or []
            if not spec.xy_bounds:
                problems.append(ConfigError(file, f"fleet[{i}].xy_bounds", f"auto: a {spec.type} robot fits "
                                            "nowhere in the scene (`twin check --free-space PNG` shows it)"))
        if spec.starts == "auto":
            (x0, y0), (x1, y1) = spec.xy_bounds or [lo[:2], hi[:2]]
            spec.starts = auto_starts(free, spec.type, spec.count, [x0, y0], [x1, y1], X_WV, taken, apart, z)
            if len(spec.starts) < spec.count:
                problems.append(ConfigError(file, f"fleet[{i}].starts", f"auto: room for {len(spec.starts)} of "
                                            f"{spec.count} {spec.type} robots, {apart:.2f} m apart"))
    return problems


def start_params(spec, j: int) -> np.ndarray:
    """The j-th start of a fleet entry as parameters (yaw in radians)."""
    st = spec.starts[j]
    return np.array(list(st[:-1]) + [math.radians(st[-1])], float)


def start_problems(scenario, checker, scene, V, F, *, file) -> list[ConfigError]:
    """Every start of the scenario inside an obstacle, each with the floor under it (when the floor is not at
    z = 0, the likely cause) and the nearest free position; then any two starts closer than the robot margin."""
    from .motion.deconflict import robot_distance
    problems, starts = [], []
    floor = None
    for i, spec in enumerate(scenario.fleet):
        for j in range(len(spec.starts)):
            key, q = f"fleet[{i}].starts[{j}]", start_params(spec, j)
            starts.append((key, spec.type, q))
            if checker.free(spec.type, q):
                continue
            if floor is None:
                floor = scene_floor(scene, V, F)
            hint = [floor_advice(floor)] if spec.type == "ground" and floor_advice(floor) else []
            near = nearest_free(checker.free, spec.type, q)
            hint.append("no free position within 3 m" if near is None else
                        f"the nearest free position is [{near[0]:.2f}, {near[1]:.2f}]")
            problems.append(ConfigError(file, key, f"{spec.starts[j]} is inside an obstacle (needs "
                                        f"{checker.required[spec.type]:.2f} m of clearance); " + "; ".join(hint)))
    margin = scenario.mission.robot_margin
    for a, (key_a, kind_a, q_a) in enumerate(starts):
        for key_b, kind_b, q_b in starts[a + 1:]:
            d = robot_distance(kind_a, q_a, kind_b, q_b)
            if d < margin:
                problems.append(ConfigError(file, key_b, f"is {d:.2f} m from {key_a} (bodies), closer than "
                                            f"mission.robot_margin = {margin} m"))
    return problems
