"""The closed loop's first step (Sec. VI-B): every robot looks around where it starts, then one goes to the
virtual camera's position s_v and maps what it sees, walking on along s_v's axis while the region is unmapped;
with several viewers, to each in turn."""
from __future__ import annotations

import math

import numpy as np

from .placement_round import MissionError, map_region

AXIS_STEPS_M = (0.0, 2.5, 5.0, 7.5, 10.0)  # how far along s_v's axis the explorer stands, in turn
BACK_OFF_M = 3.0  # how far behind each point it may stand instead, when the point is not free
PANS_RAD = (-0.4, 0.8, -0.4)  # the explorer's glance to each side and back at each stand


class Exploration:
    """Exploration of the `world`'s robots: `sense()`, `capture(robots)` and `turn({robot: yaw})` are the loop's
    (every robot into the map and the views; some robots into the map; turn on the spot, faults included), `motion` drives, `placement` says whether the
    region is mapped yet; `type_of(robot)` gives a robot's camera type. `run()` returns nothing: what it
    learns is in the map."""

    def __init__(self, problem, world, motion, placement, *, sense, capture, turn, type_of, events: list, log):
        self.problem, self.world, self.motion, self.placement = problem, world, motion, placement
        self.sense, self.capture, self.turn, self.type_of, self.events, self.log = sense, capture, turn, type_of, events, log

    def run(self) -> None:
        robots = self.world.robots
        for _ in range(8):  # a full turn in eighths: the Kinect's 62° sees all around with overlap
            self.turn({r.name: math.pi / 4 for r in robots if r.alive})
            self.sense()
        for viewer in self.problem.viewers:  # each virtual camera in turn
            if not self.explore(viewer):
                return

    def explore(self, viewer) -> bool:
        """Map what `viewer` sees: the nearest robot (a drone first) goes to its position, glances about, and
        walks on along its axis while the map shows nothing of its region. False when no one can go on."""
        p_WV, z_V = viewer.X_WV[:3, 3], viewer.X_WV[:3, 2]
        yaw = math.atan2(z_V[1], z_V[0]) % (2 * math.pi)
        alive = [r for r in self.world.robots if r.alive]
        if not alive:
            return False
        explorer = min(alive, key=lambda r: (r.kind != "aerial", np.linalg.norm(r.q[:2] - p_WV[:2])))
        t = self.type_of(explorer)
        # At s_v first (or as near as the robot fits, behind it along its axis). A virtual camera may stand
        # farther from its subject than a Kinect reaches (the car door: 9 m against 5 m): while the map shows
        # nothing in its view, the explorer walks on along the virtual camera's axis.
        for k, ahead in enumerate(AXIS_STEPS_M):
            if k and self.region_mapped(viewer):
                break
            goal = self.goal(t, p_WV, z_V, yaw, ahead)
            self.events.append({"t": round(self.world.t, 2), "event": "explore", "robot": explorer.name,
                                "viewer": viewer.name,
                                "goal": None if goal is None else [round(float(v), 3) for v in goal]})
            if goal is not None:
                where = f"{viewer.name}'s position" if ahead == 0 else f"{ahead:.1f} m along {viewer.name}'s axis"
                self.log(f"  t={self.world.t:.1f} s: {explorer.name} goes to {where}")
                if self.motion.move({explorer.name: goal}):
                    self.log(f"  {explorer.name} could not reach it; mapping from where it stopped")
            for pan in PANS_RAD:
                self.turn({explorer.name: pan} if explorer.alive else {})
                self.capture([explorer])
            if not explorer.alive or self.motion.out_of_time:
                return False
        return True

    def region_mapped(self, viewer) -> bool:
        """Does the map hold the viewer's region yet (enough of it for a placement round)?"""
        try:
            map_region(self.placement.map, self.problem, np.random.default_rng(0), [viewer])
            return True
        except MissionError:
            return False

    def goal(self, t, p_WV, z_V, yaw: float, ahead: float):
        """A free pose on the virtual camera's axis `ahead` m in front of it, or the nearest free one behind
        that point along the axis (within BACK_OFF_M), or None."""
        horizontal = max(np.linalg.norm(z_V[:2]), 1e-9)
        axis = z_V[:2] / horizontal
        for back in np.arange(0.0, BACK_OFF_M, 0.25):
            xy = p_WV[:2] + (ahead - back) * axis
            z = p_WV[2] + (ahead - back) * z_V[2] / horizontal
            params = np.array([xy[0], xy[1], yaw]) if t.kind == "ground" else np.array([xy[0], xy[1], z, yaw])
            params = np.clip(params, t.lower, t.upper)
            if self.motion.planner.planning_world().free(t.kind, params):
                return params
        return None
