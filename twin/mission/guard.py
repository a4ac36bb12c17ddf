"""The guard of the fleet's motion: does a robot's next step or the rest of its path come too close?

Pure functions over the robots' states and trajectories. The schedule (`motion/deconflict.py`) keeps moving
robots apart; these cover what it did not foresee: a robot that stopped to replan, one that could not be
scheduled and stays, and obstacles the map shows only once the robot is on its way.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..motion.deconflict import robot_distance, robot_distances
from ..plant.bodies import BODIES, ROBOT_RADIUS
from ..plant.clearance import FLOOR_TOLERANCE


def would_bump(r, q: np.ndarray, robots, robot_margin: float) -> bool:
    """Would the step to q bring robot r closer than half the robot margin to another of `robots` (and closer
    than it is now)?"""
    guard = 0.5 * robot_margin
    for o in robots:
        if o is r:
            continue
        d_new = robot_distance(r.kind, q, o.kind, o.q)
        if d_new < guard and d_new < robot_distance(r.kind, r.q, o.kind, o.q) - 1e-9:
            return True
    return False


def bump_ahead(r, traj, t: float, standing, *, acceleration: float, step_s: float, robot_margin: float) -> bool:
    """Would r, going on along `traj` from t for as long as braking takes (v / a_max, and a step to see it),
    come within `would_bump`'s distance of one of the `standing` robots?"""
    v = float(np.linalg.norm(traj.derivative(t, 1)[:-1]))
    if v < 1e-6:
        return False
    horizon = v / acceleration + 2 * step_s
    Q = traj.values(np.arange(t, t + horizon, step_s) + step_s)
    guard = 0.5 * robot_margin
    for o in standing:
        if o is not r:
            d = robot_distances(r.kind, Q, o.kind, o.q[None])
            if d.min() < guard and d.min() < robot_distance(r.kind, r.q, o.kind, o.q) - 1e-9:
                return True
    return False


def obstacle_points(occupied: np.ndarray, resolution: float) -> dict:
    """The mapped obstacles as each robot kind meets them: for ground robots, in the plane, the voxels whose cell
    overlaps the body's height (`BODIES`: above the floor tolerance, below its top); for aerial robots every
    voxel, in space. Two masks over the voxels: the trees are built per path, over the few voxels near it."""
    z = occupied[:, 2]
    half = 0.5 * resolution
    low = occupied[(z - half >= FLOOR_TOLERANCE - 1e-9) & (z - half < BODIES["ground"].height)]
    return {"ground": low[:, :2], "aerial": occupied}


def blocked_ahead(r, traj, t: float, points: np.ndarray, resolution: float, *, dt: float = 0.1) -> bool:
    """Does the rest of `traj` from t bring the robot's body within half its clearance of a mapped obstacle
    (`obstacle_points` of its kind)? Voxel centres lie half a voxel inside the surface they stand for. Only
    the voxels in the path's box grown by that distance can be that close, so the tree holds those alone
    (`make bench` times it beside a tree over the whole map)."""
    ts = np.arange(t, traj.end_time(), dt)
    if not len(ts) or not len(points):
        return False
    Q = traj.values(ts)
    X = Q[:, :points.shape[1]]
    need = ROBOT_RADIUS[r.kind] + 0.5 * r.spec.clearance + 0.5 * resolution
    near = points[np.all((points >= X.min(axis=0) - need) & (points <= X.max(axis=0) + need), axis=1)]
    if not len(near):
        return False
    d, _ = cKDTree(near).query(X, distance_upper_bound=need)
    return bool(np.any(d < need))
