"""The simulated fleet (issue 16): one Drake Simulator advances the twin's diagram, whose controller
(`plant/fleet_control.py`) makes each robot's joints track its planned trajectory."""
from __future__ import annotations

import math

import numpy as np

from ..plant.fleet_control import RobotJoints


class SimulatedFleet:
    """One Drake Simulator over the twin's whole diagram: the robots start at `starts` (name -> q), follow the
    trajectories `follow` gives them, and `advance` steps the plant and returns where they are. It keeps each
    robot's tracking error |p - p_d| of its position: the largest over the run, and its RMS while a trajectory
    moves it."""

    def __init__(self, twin, starts: dict):
        from pydrake.systems.analysis import Simulator
        from ..plant.diagram import pose_robots
        from .trajectory import Trajectory
        self._twin, self._controller = twin, twin.controller
        self.simulator = Simulator(twin.diagram)
        self.context = self.simulator.get_mutable_context()
        pose_robots(twin, self.context, starts)
        self._joints = {r.name: RobotJoints(twin.plant, r.name, r.type) for r in twin.robots}
        for r in twin.robots:
            if r.name in starts:
                self._controller.set_reference(r.name, Trajectory.hold(r.type, starts[r.name]))
        self._error_max = {name: 0.0 for name in starts}
        self._error_sq, self._error_n = dict.fromkeys(starts, 0.0), dict.fromkeys(starts, 0)
        self._stopping: dict = {}  # the braking trajectory a robot whose plan was withdrawn follows
        self.simulator.Initialize()

    def follow(self, name: str, trajectory) -> None:
        self._controller.set_reference(name, trajectory)

    def poses(self) -> dict:
        q = self._twin.plant.GetPositions(self._twin.plant.GetMyContextFromRoot(self.context))
        return {name: q[j.q] for name, j in self._joints.items()}

    def advance(self, t: float, moving=()) -> dict:
        """Simulate up to time t; robots not in `moving` whose trajectory has not ended brake to rest along it
        at their acceleration limit (`braking_trajectory`). Returns name -> q of every robot."""
        from .trajectory import braking_trajectory
        now = self.context.get_time()
        for name in self._error_max:
            ref = self._controller.reference(name)
            if name not in moving and ref.end_time() > now and ref is not self._stopping.get(name):
                stop = braking_trajectory(ref, now, self._controller.limits(name)[1])  # along its path
                self._stopping[name] = stop
                self._controller.set_reference(name, stop)
        self.simulator.AdvanceTo(t)
        poses = self.poses()
        for name in self._error_max:
            ref = self._controller.reference(name)
            e = float(np.linalg.norm(poses[name][:-1] - ref.value(t)[:-1]))
            self._error_max[name] = max(self._error_max[name], e)
            if ref.start_time() <= t <= ref.end_time() and ref.polynomial is not None:
                self._error_sq[name] += e * e
                self._error_n[name] += 1
        return poses

    def tracking(self) -> dict:
        """name -> {max_m, rms_m}: the largest position error, and its RMS while the robot was moving."""
        return {name: {"max_m": round(self._error_max[name], 4),
                       "rms_m": round(math.sqrt(self._error_sq[name] / max(1, self._error_n[name])), 4)}
                for name in self._error_max}
