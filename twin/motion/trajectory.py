"""Rest-to-rest trajectories along a polyline, as one Drake PiecewisePolynomial of the robot's configuration.

A robot follows a path vertex by vertex: at each vertex it stops, turns in place to face the next segment (so
its forward camera looks where it goes), then drives the straight segment with a trapezoidal speed profile
(accelerate at a_max, cruise at v_max, brake at a_max; a triangle when the segment is too short to reach v_max).
At the last vertex it turns to the goal yaw. Turns use the same profile on the yaw angle (yaw_rate_max,
yaw_acc_max), the short way round.

Every phase is a polynomial of degree ≤ 2 in time, so `PiecewisePolynomial.CubicHermite` with knots at the
phase boundaries (position and velocity at each) reproduces it exactly.
"""
from __future__ import annotations

import copy
import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

_EPS = 1e-9


def wrap_angle(a):
    """Angle(s) wrapped to (-π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def trapezoid_profile(distance: float, v_max: float, a_max: float) -> list[tuple[float, float, float]]:
    """Knots (t, s, ṡ) of the time-optimal rest-to-rest motion over `distance` ≥ 0 with |ṡ| ≤ v_max,
    |s̈| ≤ a_max: (0, 0, 0), end of acceleration, [end of cruise,] (T, distance, 0). Between knots s(t) is
    quadratic (acceleration, braking) or linear (cruise)."""
    if distance <= _EPS:
        return [(0.0, 0.0, 0.0)]
    t_acc = v_max / a_max
    d_acc = 0.5 * v_max * t_acc
    if 2 * d_acc >= distance:  # triangular: peak speed sqrt(a L) < v_max
        t_p = math.sqrt(distance / a_max)
        return [(0.0, 0.0, 0.0), (t_p, 0.5 * distance, a_max * t_p), (2 * t_p, distance, 0.0)]
    t_cruise = (distance - 2 * d_acc) / v_max
    return [(0.0, 0.0, 0.0), (t_acc, d_acc, v_max), (t_acc + t_cruise, distance - d_acc, v_max),
            (2 * t_acc + t_cruise, distance, 0.0)]


class Trajectory:
    """A robot's motion q(t): (x, y, yaw) for kind "ground", (x, y, z, yaw) for "aerial"; yaw is continuous
    (unwrapped) in radians. Before start_time() the robot holds its start, after end_time() its goal.

    `polynomial` is the Drake PiecewisePolynomial (absolute times), or None for a robot that does not move."""

    def __init__(self, polynomial: PiecewisePolynomial | None, kind: str, *, length: float,
                 q_hold=None, t_hold: float = 0.0):
        if kind not in ("ground", "aerial"):
            raise ValueError(f"unknown robot kind {kind!r}")
        self.polynomial = polynomial
        self.kind = kind
        self._length = float(length)
        self._q_hold = None if q_hold is None else np.asarray(q_hold, dtype=float)
        self._t_hold = float(t_hold)

    @classmethod
    def hold(cls, kind: str, q, t: float = 0.0) -> "Trajectory":
        """A robot standing at q (start = end = t)."""
        return cls(None, kind, length=0.0, q_hold=q, t_hold=t)

    def start_time(self) -> float:
        return self._t_hold if self.polynomial is None else self.polynomial.start_time()

    def end_time(self) -> float:
        return self._t_hold if self.polynomial is None else self.polynomial.end_time()

    def duration(self) -> float:
        return self.end_time() - self.start_time()

    def length(self) -> float:
        """Path length travelled by the robot's reference point (x, y[, z]; turns in place add nothing), m."""
        return self._length

    def value(self, t: float) -> np.ndarray:
        """q(t), clamped to the start before start_time() and to the goal after end_time()."""
        if self.polynomial is None:
            return self._q_hold.copy()
        t = min(max(float(t), self.start_time()), self.end_time())
        return self.polynomial.value(t).ravel()

    def derivative(self, t: float, order: int = 1) -> np.ndarray:
        """d^order q / dt^order at t (the velocity, order 1, or the acceleration, 2); 0 outside the motion."""
        if self.polynomial is None or not self.start_time() <= t <= self.end_time():
            return np.zeros(len(self.value(t)))
        if not hasattr(self, "_derivatives"):
            self._derivatives = {}
        if order not in self._derivatives:
            self._derivatives[order] = self.polynomial.derivative(order)
        return self._derivatives[order].value(float(t)).ravel()

    def values(self, ts) -> np.ndarray:
        """q at each time of ts (N,) -> (N, nq), clamped like value()."""
        ts = np.clip(np.asarray(ts, dtype=float).ravel(), self.start_time(), self.end_time())
        if self.polynomial is None:
            return np.tile(self._q_hold, (len(ts), 1))
        return self.polynomial.vector_values(ts).T

    def delayed(self, dt: float) -> "Trajectory":
        """The same motion started dt seconds later."""
        if self.polynomial is None:
            return Trajectory.hold(self.kind, self._q_hold, self._t_hold + dt)
        pp = copy.deepcopy(self.polynomial)
        pp.shiftRight(float(dt))
        return Trajectory(pp, self.kind, length=self._length)

    def __repr__(self) -> str:
        return (f"Trajectory({self.kind}, t=[{self.start_time():.2f}, {self.end_time():.2f}] s, "
                f"{self._length:.2f} m)")


def trapezoid_trajectory(waypoints, *, v_max: float, a_max: float, yaw_start: float, yaw_goal: float,
                         yaw_rate_max: float, yaw_acc_max: float | None = None, t0: float = 0.0) -> Trajectory:
    """Rest-to-rest motion through the polyline `waypoints` (list of (2,) ground or (3,) aerial positions).

    Per segment: turn in place to its heading (atan2 of its xy direction; a vertical aerial segment keeps the
    yaw it has), then the trapezoid_profile along it. Finally turn to yaw_goal. Turns take the short way and use
    trapezoid_profile on the angle with yaw_rate_max and yaw_acc_max (default: full rate in 0.25 s).
    Knots (q, q̇) at every phase boundary -> one PiecewisePolynomial.CubicHermite, exact for these phases.
    """
    P = [np.asarray(p, dtype=float).ravel() for p in waypoints]
    if not P:
        raise ValueError("trapezoid_trajectory needs at least one waypoint")
    d = len(P[0])
    if d not in (2, 3):
        raise ValueError(f"waypoints must be (x, y) or (x, y, z), got {d} coordinates")
    kind = "ground" if d == 2 else "aerial"
    if min(v_max, a_max, yaw_rate_max) <= 0:
        raise ValueError("v_max, a_max and yaw_rate_max must be > 0")
    yaw_acc_max = yaw_acc_max if yaw_acc_max is not None else 4.0 * yaw_rate_max

    t, p, yaw = float(t0), P[0], float(yaw_start)
    breaks, q, qd = [t], [np.append(p, yaw)], [np.zeros(d + 1)]

    def turn(target: float):
        nonlocal t, yaw
        delta = float(wrap_angle(target - yaw))
        if abs(delta) <= _EPS:  # no turn: no knots (a zero-length one would repeat a break time)
            return
        sign = 1.0 if delta >= 0 else -1.0
        for tk, s, sd in trapezoid_profile(abs(delta), yaw_rate_max, yaw_acc_max)[1:]:
            if t + tk > breaks[-1]:
                breaks.append(t + tk)
                q.append(np.append(p, yaw + sign * s))
                qd.append(np.append(np.zeros(d), sign * sd))
        t, yaw = breaks[-1], yaw + delta

    length = 0.0
    for p_next in P[1:]:
        step = p_next - p
        L = float(np.linalg.norm(step))
        if L <= _EPS:
            continue
        if np.linalg.norm(step[:2]) > 1e-6:  # a purely vertical segment has no heading
            turn(math.atan2(step[1], step[0]))
        u = step / L
        for tk, s, sd in trapezoid_profile(L, v_max, a_max)[1:]:
            if t + tk > breaks[-1]:  # times must increase: a knot rounding puts on the last one is dropped
                breaks.append(t + tk)
                q.append(np.append(p + s * u, yaw))
                qd.append(np.append(sd * u, 0.0))
        q[-1][:d] = p_next  # exact vertex, no rounding from p + L u
        t, p, length = breaks[-1], p_next, length + L
    turn(yaw_goal)

    if len(breaks) == 1:
        return Trajectory.hold(kind, q[0], t0)
    pp = PiecewisePolynomial.CubicHermite(np.array(breaks), np.array(q).T, np.array(qd).T)
    return Trajectory(pp, kind, length=length)


def braking_trajectory(traj: Trajectory, t: float, a_max: float, *, dt: float = 0.05) -> Trajectory:
    """The robot on `traj` brakes to rest from time t along the same path, at most a_max (m/s²).

    Cruising (speed v): the rest of the path is re-timed by the warp φ(τ) = τ − τ²/(2T), T = v / a_max, so the
    speed falls linearly to 0 over v²/(2 a_max) of path. Accelerating: T = 2 v / a_max, because the path's own
    speed may reach 2 v over the warp (its acceleration, scaled by φ'², only offsets the braking). Already braking (to a
    vertex) or turning in place: the trajectory up to its next rest is the stop. At rest: a hold. Knots every
    ≤ dt with the exact warped velocity q̇ φ', joined by cubic Hermite segments."""
    q_now = traj.value(t)
    if traj.polynomial is None or t >= traj.end_time():
        return Trajectory.hold(traj.kind, q_now, t)
    t = max(t, traj.start_time())
    d = 2 if traj.kind == "ground" else 3
    qdot = traj.polynomial.derivative(1)

    def speed(time: float) -> float:
        return float(np.linalg.norm(qdot.value(time).ravel()[:d]))

    if np.linalg.norm(qdot.value(t).ravel()) < 1e-6:
        return Trajectory.hold(traj.kind, q_now, t)
    v = speed(t)
    if v < 1e-6 or speed(min(t + 1e-3, traj.end_time())) < v - 1e-9:
        # turning in place, or braking already: on to the next rest
        rests = [b for b in traj.polynomial.get_segment_times()
                 if b > t + 1e-9 and np.linalg.norm(qdot.value(b).ravel()) < 1e-6]
        t_end = min(rests) if rests else traj.end_time()
        times = ts = np.linspace(t, t_end, max(2, int(math.ceil((t_end - t) / dt)) + 1))
        rate = np.ones(len(ts))
    else:  # cruising: T = v / a_max; accelerating: twice that, as the path's own speed may double meanwhile
        accelerating = speed(min(t + 1e-3, traj.end_time())) > v + 1e-9
        T = (2.0 if accelerating else 1.0) * v / a_max
        tau = np.linspace(0.0, T, max(2, int(math.ceil(T / dt)) + 1))
        times, ts, rate = t + tau, t + tau - tau ** 2 / (2 * T), 1.0 - tau / T  # rate = φ'(τ)
    Q = traj.values(ts)
    Qd = np.array([qdot.value(x).ravel() for x in ts]) * rate[:, None]
    Qd[-1] = 0.0
    length = float(np.sum(np.linalg.norm(np.diff(Q[:, :d], axis=0), axis=1)))
    return Trajectory(PiecewisePolynomial.CubicHermite(times, Q.T, Qd.T), traj.kind, length=length)
