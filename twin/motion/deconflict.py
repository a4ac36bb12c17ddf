"""Keeping robots apart: analytic distances between their collision shapes and prioritised planning by delays.

Shapes (as in models/robots/*.sdf): a ground robot is a solid cylinder of radius 0.20 m standing on z = 0,
0.5 m tall, its axis through (x, y); an aerial robot is a sphere of radius 0.30 m centred at (x, y, z).

`prioritised_schedule` is prioritised planning (Erdmann & Lozano-Pérez 1987) restricted to the time axis:
each robot keeps its own path and, in priority order, is given the smallest start delay at which it stays a
margin away from every robot scheduled before it and from every robot that does not move.
"""
from __future__ import annotations

import numpy as np

from ..plant.bodies import BODIES
from .trajectory import Trajectory

CYLINDER_RADIUS, CYLINDER_HEIGHT = BODIES["ground"].radius, BODIES["ground"].height  # ground robot, m
SPHERE_RADIUS = BODIES["aerial"].radius  # aerial robot, m


def _positions(kind: str, Q) -> np.ndarray:
    """Robot parameters (N, nq) -> reference points (N, 3): ground (x, y, 0), aerial (x, y, z)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if kind == "ground":
        return np.column_stack([Q[:, 0], Q[:, 1], np.zeros(len(Q))])
    if kind == "aerial":
        return Q[:, :3].copy()
    raise ValueError(f"unknown robot kind {kind!r}")


def sphere_cylinder_distance(c_W, p_W, *, sphere_radius: float, cylinder_radius: float,
                             cylinder_height: float) -> np.ndarray:
    """Signed distance between spheres centred at c_W (N, 3) and upright solid cylinders whose bottom centre is
    p_W (N, 3): |c - closest point of the cylinder| - r_s outside, -(depth of c inside the cylinder) - r_s
    inside. (N,), m."""
    c_W, p_W = np.atleast_2d(c_W), np.atleast_2d(p_W)
    rho = np.linalg.norm(c_W[:, :2] - p_W[:, :2], axis=1)
    z = c_W[:, 2] - p_W[:, 2]
    radial_out = np.maximum(rho - cylinder_radius, 0.0)
    vertical_out = np.maximum(np.maximum(-z, z - cylinder_height), 0.0)
    outside = np.hypot(radial_out, vertical_out)
    depth = np.minimum(cylinder_radius - rho, np.minimum(z, cylinder_height - z))  # > 0 only inside
    return np.where((radial_out > 0) | (vertical_out > 0), outside, -depth) - sphere_radius


def robot_distances(kind_a: str, Q_a, kind_b: str, Q_b) -> np.ndarray:
    """robot_distance for rows of Q_a and Q_b (N, nq each, or one of them a single row) -> (N,), m."""
    p_a, p_b = _positions(kind_a, Q_a), _positions(kind_b, Q_b)
    if kind_a == "ground" and kind_b == "ground":  # same height range: the distance is in the plane
        return np.linalg.norm(p_a[:, :2] - p_b[:, :2], axis=1) - 2 * CYLINDER_RADIUS
    if kind_a == "aerial" and kind_b == "aerial":
        return np.linalg.norm(p_a - p_b, axis=1) - 2 * SPHERE_RADIUS
    c, p = (p_a, p_b) if kind_a == "aerial" else (p_b, p_a)
    return sphere_cylinder_distance(c, p, sphere_radius=SPHERE_RADIUS, cylinder_radius=CYLINDER_RADIUS,
                                    cylinder_height=CYLINDER_HEIGHT)


def robot_distance(kind_a: str, q_a, kind_b: str, q_b) -> float:
    """Distance between the collision shapes of two robots at q_a and q_b ((x, y[, yaw]) ground, (x, y, z[, yaw])
    aerial), m; ≤ 0 when they touch or overlap (then minus the penetration, exact for two cylinders or two
    spheres; for sphere-cylinder minus the sphere centre's depth minus the sphere radius)."""
    return float(robot_distances(kind_a, q_a, kind_b, q_b)[0])


def _grid(t_lo: float, t_hi: float, dt: float) -> np.ndarray:
    """Times from t_lo to t_hi every dt, t_hi included."""
    n = max(int(np.ceil((t_hi - t_lo) / dt - 1e-9)), 0)
    return np.append(t_lo + dt * np.arange(n), t_hi) if n else np.array([t_lo])


def prioritised_schedule(trajectories: dict, kinds: dict, static: dict, *, margin: float, dt: float = 0.1,
                         max_delay: float = 60.0, delay_step: float = 0.5, reorder: bool = False
                         ) -> tuple[dict, list]:
    """Start delays that keep robots `margin` apart (robot_distance ≥ margin, sampled every dt).

    Robots are taken in the order of `trajectories` (first = highest priority). Each gets the smallest delay in
    0, delay_step, ... ≤ max_delay at which, over the whole mission (every robot holds its start before it
    starts and its goal after it ends), it keeps the margin from every robot scheduled before it and from every
    robot of `static` (name -> q, robots that do not move this round). A robot with no such delay stays where
    it is: it is returned as a `Trajectory.hold` at its start, listed in the second result, and is a static
    obstacle for the robots after it (robots before it were not planned around it: check min_separation).
    reorder=True: when some robot fails, try again with the first failed robot moved to the front, up to one
    try per robot, and keep the try with the fewest failures.
    `kinds` maps every name (moving and static) to "ground" / "aerial".
    Returns ({name: scheduled Trajectory}, [names that could not be scheduled]).
    """
    if not trajectories:
        return {}, []
    t_lo = min(tr.start_time() for tr in trajectories.values())
    t_hi = max(tr.end_time() for tr in trajectories.values()) + max_delay
    grid = _grid(t_lo, t_hi, dt)
    delays = np.arange(0.0, max_delay + 1e-9, delay_step)
    order = list(trajectories)
    best = None
    for _ in range(len(order) if reorder else 1):
        out, failed = _schedule_in_order(order, trajectories, kinds, static, grid, delays, margin)
        if best is None or len(failed) < len(best[1]):
            best = ({n: out[n] for n in trajectories}, failed)
        if not failed:
            break
        order = [failed[0]] + [n for n in order if n != failed[0]]
    return best


def _schedule_in_order(order, trajectories, kinds, static, grid, delays, margin) -> tuple[dict, list]:
    """One pass of prioritised_schedule over the robots in `order`."""
    # obstacles as (kind, q on the grid (N, nq), or one row for a robot that stands still)
    obstacles = [(kinds[n], np.atleast_2d(np.asarray(q, dtype=float))) for n, q in static.items()]
    out, failed = {}, []
    for name in order:
        tr, kind = trajectories[name], kinds[name]
        chosen = None
        for delay in delays:
            cand = tr.delayed(delay)
            Q = cand.values(grid)
            if all(robot_distances(kind, Q, k_o, Q_o).min() >= margin for k_o, Q_o in obstacles):
                chosen = cand
                break
        if chosen is None:  # it waits where it is for good
            failed.append(name)
            q0 = tr.value(tr.start_time())
            chosen = Trajectory.hold(kind, q0, tr.start_time())
            obstacles.append((kind, q0[None]))
        else:
            obstacles.append((kind, Q if chosen.polynomial is not None else Q[:1]))
        out[name] = chosen
    return out, failed


def min_separation(trajectories: dict, kinds: dict, static: dict, dt: float = 0.1) -> tuple[float, tuple | None]:
    """The smallest robot_distance between any two robots (moving ones and `static` ones) over the mission,
    sampled every dt -> (distance, (name_a, name_b, t)); (inf, None) for fewer than two robots."""
    names = list(trajectories) + list(static)
    if len(names) < 2:
        return float("inf"), None
    if trajectories:
        grid = _grid(min(tr.start_time() for tr in trajectories.values()),
                     max(tr.end_time() for tr in trajectories.values()), dt)
    else:
        grid = np.array([0.0])
    Q = {n: tr.values(grid) for n, tr in trajectories.items()}
    Q.update({n: np.tile(np.asarray(q, dtype=float), (len(grid), 1)) for n, q in static.items()})
    best, where = float("inf"), None
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            dist = robot_distances(kinds[a], Q[a], kinds[b], Q[b])
            j = int(np.argmin(dist))
            if dist[j] < best:
                best, where = float(dist[j]), (a, b, float(grid[j]))
    return best, where
