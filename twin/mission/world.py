"""The closed loop's world: the fleet simulated in the twin's diagram, its sensors, the exact collision checks.

`World` is the only part of the loop that touches the diagram's context. It owns the clock, the robots' poses
(read back from one Drake Simulator, `motion/tracking.py`), what their depth cameras and laser scanners measure,
and the count of contacts with the true geometry. The loop tells it what the robots should follow and when to
capture; it answers with poses and measurements (clouds in the world frame), never with the map.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..motion.deconflict import robot_distance
from ..motion.tracking import SimulatedFleet
from ..motion.trajectory import trapezoid_trajectory, wrap_angle
from ..perception.cloud import depth_image_to_cloud_W
from ..perception.lidar import planar_scan_W
from ..plant.bodies import BODIES, ROBOT_RADIUS
from ..plant.clearance import CLEARANCE_CAP


@dataclass
class FleetRobot:
    """A robot's state in the mission: where it is, whether it still works, how far it went."""

    name: str
    kind: str
    spec: object
    robot: object  # the plant's Robot (its sensor, X_BC, camera)
    q: np.ndarray  # ground (x, y, yaw), aerial (x, y, z, yaw)
    alive: bool = True
    travelled: float = 0.0
    goal: np.ndarray | None = None


HOLD_TOL = 0.02  # m and rad: a robot this near a pose stands at it (the simulated fleet settles within mm)


def at_pose(q, params, tol: float = HOLD_TOL) -> bool:
    """Does a robot at q stand at `params` (position within tol, yaw within tol modulo 2π: the simulated yaw
    joint winds on past 2π, the optimiser's yaw lies in [0, 2π))?"""
    q, params = np.asarray(q, float), np.asarray(params, float)
    return bool(np.all(np.abs(q[:-1] - params[:-1]) <= tol) and abs(wrap_angle(q[-1] - params[-1])) <= tol)


@dataclass
class Timings:
    optimise: float = 0.0
    plan: float = 0.0
    simulate: float = 0.0  # rendering the sensors and stepping the robots
    map: float = 0.0  # noise, clouds, OctoMap insertion, the map's geometry

    def to_json(self) -> dict:
        return {k: round(v, 3) for k, v in self.__dict__.items()}


def self_filter(p_WP: np.ndarray, robots: list[FleetRobot], margin: float = 0.1) -> np.ndarray:
    """Drops the points that fall on the fleet's own bodies (the fleet knows where its robots are)."""
    keep = np.ones(len(p_WP), bool)
    for r in robots:
        radius = ROBOT_RADIUS[r.kind] + margin
        if r.kind == "ground":
            near = (np.linalg.norm(p_WP[:, :2] - r.q[:2], axis=1) < radius) & (p_WP[:, 2] < BODIES["ground"].height + margin)
        else:
            near = np.linalg.norm(p_WP - r.q[:3], axis=1) < radius
        keep &= ~near
    return p_WP[keep]


class World:
    """The fleet of `problem` from `robots`' start poses, simulated; `events` is the loop's log (collisions
    are appended to it), `rng` draws the sensors' noise, `timings` is charged for simulating and rendering."""

    def __init__(self, problem, robots: list[FleetRobot], *, rng, events: list, timings: Timings):
        self.problem, self.robots, self.rng, self.events, self.timings = problem, robots, rng, events, timings
        self.spec = problem.scenario.mission
        self.t = 0.0
        self.fleet = SimulatedFleet(problem.twin, {r.name: r.q for r in robots})
        self.context = self.fleet.context
        self.visualizer = problem.twin.visualizer
        self.collisions = {"robot_environment": 0, "robot_robot": 0}
        self.min_clearance: dict = {}  # each robot's least distance to the true geometry (at most CLEARANCE_CAP)
        self.min_robot_distance = math.inf
        self._touching: set = set()
        self._checked_at: dict = {}  # each robot's pose at the last collision check

    # --- time and motion -------------------------------------------------------------------------------------
    def simulate(self, trajs: dict) -> None:
        """The fleet simulated up to self.t, the robots of `trajs` following them (the others stop where they
        are): every robot's pose, and the distance it travelled, from the simulated state."""
        for name, traj in trajs.items():
            self.fleet.follow(name, traj)
        poses = self.fleet.advance(self.t, moving=set(trajs))
        for r in self.robots:
            q = poses[r.name]
            r.travelled += float(np.linalg.norm(q[:-1] - r.q[:-1]))
            r.q = q

    def turn(self, turns: dict, yaw_rate: float) -> None:
        """Robots turn on the spot by `turns` (name -> rad) at `yaw_rate` (rad/s); nobody else moves (turning
        is collision-free: the bodies are round)."""
        by_name = {r.name: r for r in self.robots}
        trajs = {}
        for name, delta in turns.items():
            r = by_name[name]
            dims = 2 if r.kind == "ground" else 3
            trajs[name] = trapezoid_trajectory([r.q[:dims]], v_max=1.0, a_max=1.0, yaw_start=float(r.q[-1]),
                                               yaw_goal=float(r.q[-1] + delta), yaw_rate_max=yaw_rate, t0=self.t)
        self.t = max([self.t] + [t.end_time() for t in trajs.values()])
        self.simulate(trajs)

    # --- sensors ---------------------------------------------------------------------------------------------
    def capture(self, robots=None, *, X_WC_of) -> list[tuple[np.ndarray, np.ndarray]]:
        """What the working robots measure now: each one's depth image (RgbdSensor, on the simulated state) as
        a world cloud with Kinect noise (`mission.depth_noise`) and its own bodies filtered out, and each
        ground robot's planar laser scan (`mission.lidar_height`). `X_WC_of(robot)` is its camera pose.
        Returns (points_W, origin_W) pairs, scans first."""
        t0 = time.perf_counter()
        robots = [r for r in (robots or self.robots) if r.alive]  # a failed robot's sensors are dark
        images = []
        for r in robots:
            img = self.problem.twin.diagram.GetOutputPort(f"{r.name}_depth").Eval(self.context)
            intr = r.robot.sensor.default_depth_render_camera().core().intrinsics()
            images.append((r, np.array(img.data, dtype=float)[:, :, 0], intr))
        self.timings.simulate += time.perf_counter() - t0
        noise = self.rng if self.spec.depth_noise else None
        out, h = [], self.spec.lidar_height
        for r in robots:
            if r.kind == "ground" and h is not None:
                p_WL = np.array([r.q[0], r.q[1], h])
                scan = planar_scan_W(self.problem.scene, p_WL, float(r.q[-1]), rng=noise)
                if len(scan):
                    out.append((scan, p_WL))
        for r, depth, intr in images:
            X_WC = X_WC_of(r)
            # Kinect noise on the sampled pixels only (same distribution as noising the image, 50x cheaper)
            cloud = depth_image_to_cloud_W(depth, intr.focal_x(), intr.focal_y(), intr.center_x(),
                                           intr.center_y(), X_WC, rng=noise)
            cloud = self_filter(cloud, self.robots)
            if len(cloud):
                out.append((cloud, X_WC[:3, 3]))
        return out

    # --- the true geometry -----------------------------------------------------------------------------------
    def check_collisions(self) -> None:
        """Against the true geometry, exactly, over each robot's move since the last check (taken straight: at
        most speed x step_s on a smooth trajectory): each robot's body with the environment (`swept_free`), and
        every pair of robots, their distance at the moves' midpoints less half of each move. Nothing is missed
        but the path's bow off its chord (a dt² / 8: 0.6 mm at 0.5 m/s² and 0.1 s), and a contact may be
        counted up to half a move (≤ 2.5 cm at 0.5 m/s and 0.1 s) early."""
        checker, touching = self.problem.checker, set()
        last = {r.name: self._checked_at.get(r.name, r.q) for r in self.robots}
        for r in self.robots:
            if not checker.swept_free(r.kind, last[r.name], r.q, need=ROBOT_RADIUS[r.kind]):
                touching.add((r.name,))
            if r.alive:  # capped at the least so far: one query while the robot is farther than that
                least = self.min_clearance.get(r.name, CLEARANCE_CAP)
                self.min_clearance[r.name] = min(least, checker.clearance(r.kind, r.q, cap=least))
        mid = {r.name: (np.asarray(last[r.name], float) + r.q) / 2 for r in self.robots}
        half = {r.name: 0.5 * float(np.linalg.norm(r.q[:-1] - np.asarray(last[r.name], float)[:-1]))
                for r in self.robots}
        for i, a in enumerate(self.robots):
            for b in self.robots[i + 1:]:
                self.min_robot_distance = min(self.min_robot_distance, robot_distance(a.kind, a.q, b.kind, b.q))
                if robot_distance(a.kind, mid[a.name], b.kind, mid[b.name]) - half[a.name] - half[b.name] <= 0:
                    touching.add((a.name, b.name))
        self._checked_at = {r.name: np.array(r.q, float) for r in self.robots}
        by_name = {r.name: r for r in self.robots}
        for contact in touching - self._touching:  # a new contact, not one that goes on
            self.collisions["robot_environment" if len(contact) == 1 else "robot_robot"] += 1
            self.events.append({"t": round(self.t, 2), "event": "collision", "robots": list(contact),
                                "poses": [[round(float(v), 3) for v in by_name[n].q] for n in contact]})
        self._touching = touching

    def publish(self) -> None:
        """Meshcat (and its recording) shows the simulated state now."""
        if self.visualizer is not None:
            self.problem.twin.diagram.ForcedPublish(self.context)

    def record(self) -> dict:
        """The world's part of result.json."""
        return {"collisions": dict(self.collisions), "min_robot_distance_m": self.min_robot_distance,
                "tracking_error_m": self.fleet.tracking(),  # the simulated robots against their plans
                "min_clearance_m": {n: round(c, 4) for n, c in self.min_clearance.items()}}
