"""The fleet's motion in the closed loop: drive the simulated robots to their goals, safely.

`FleetMotion.move(goals)` asks the `FleetPlanner` (planning.py) for paths on the current OctoMap and start
delays that keep the robots apart, then steps the `World` until they arrive: capturing every capture period
(the loop's `on_capture`), braking and replanning a robot whose path the new map blocks or a standing robot is
in (guard.py), and letting the loop inject faults (`on_step`). It returns the robots that could not get there;
it reads the map and never writes it.
"""
from __future__ import annotations

import time

import numpy as np

from ..motion.trajectory import Trajectory, braking_trajectory
from .guard import blocked_ahead, bump_ahead, obstacle_points, would_bump
from .planning import FleetPlanner
from .world import at_pose

MAX_WAIT_S = 30.0  # s: a robot the guard holds longer than this gives up its goal


class FleetMotion:
    """Motion of the `world`'s robots on `occ_map` (read only). `on_capture()` and `on_step(trajs)` are the
    loop's (sense and map; faults); the rest of the arguments are the `FleetPlanner`'s. `meshcat`, when given,
    shows each move's paths."""

    def __init__(self, problem, world, occ_map, *, rng, events: list, timings, apart_rule, on_capture, on_step,
                 homes: dict, meshcat=None):
        self.planner = FleetPlanner(problem, world, occ_map, rng=rng, events=events, timings=timings,
                                    apart_rule=apart_rule, homes=homes)
        self.spec, self.world, self.map, self.events, self.timings = problem.scenario.mission, world, occ_map, \
            events, timings
        self.on_capture, self.on_step, self.meshcat = on_capture, on_step, meshcat
        self.robots, self.by_name = world.robots, self.planner.by_name
        self.emergency_stops = 0  # stops not time-parameterised (the guard, or a block too near to brake for)
        self.out_of_time = False  # a move ran past mission.max_sim_time_s

    def _event(self, event: str, name: str, **extra) -> None:
        self.events.append({"t": round(self.world.t, 2), "event": event, "robot": name, **extra})

    def move(self, goals: dict[str, np.ndarray], *, one_by_one: bool = True, break_cycles: bool = True) -> list[str]:
        """Drive/fly the robots to `goals` (robot -> params) at once; returns the robots that could not get there.
        Cycles of goals (each where the next robot stands, `goal_cycle`) are broken first: one robot of each
        waits aside (`FleetPlanner.parkers`) while the others move, then goes (`break_cycles`). Robots that were
        held up (no start delay fitted them in, or only other robots were in the way) then go again, now that
        the others stand at their goals (`one_by_one`): together, with the cycles among them broken, and then
        one at a time around the rest; while each pass gets one of them there."""
        if break_cycles and (parked := self.planner.parkers(goals)):
            failed = self.move({**goals, **parked}, one_by_one=one_by_one, break_cycles=False)
            return [n for n in failed if n not in parked] + \
                self.move({n: goals[n] for n in parked}, one_by_one=one_by_one, break_cycles=False)
        static = tuple(r for r in self.robots if r.name not in goals)  # parked robots are obstacles
        # robots at their goals already stay: paths keep off them where they can (exactly: the schedule)
        there = {n for n, g in goals.items() if at_pose(self.by_name[n].q, g)}
        standing = tuple(self.by_name[n] for n in there)
        goals = {n: g for n, g in goals.items() if n not in there}
        trajs, failed, waiting = self._arrange(goals, static, standing)
        if self.meshcat is not None:
            self._draw_paths(trajs)
        failed += self._drive(trajs)
        self.on_capture()
        def can_go(names: list[str]) -> list[str]:  # working, and the map (or a failed robot) does not block it
            return [n for n in names if self.by_name[n].alive and n not in self.planner.no_path]

        while one_by_one and not self.out_of_time and (waiting := can_go(waiting)):
            left = self.move({n: goals[n] for n in waiting}, one_by_one=False) if len(waiting) > 1 else waiting
            for name in can_go(left):
                if not self.out_of_time and not self.move({name: goals[name]}, one_by_one=False):
                    left = [n for n in left if n != name]
                    self._event("moved-alone", name)
            failed = [n for n in failed if n not in waiting or n in left]
            if len(left) == len(waiting):
                break
            waiting = left
        return failed

    def _arrange(self, goals: dict, static: tuple, standing: tuple) -> tuple[dict, list, list]:
        """Scheduled trajectories for the robots of `goals` around the `static` robots (obstacles to the planner)
        and the `standing` ones (at their goals: kept off where possible), the robots that will not get there in
        this move, and those of them that may go one by one after it: those no start delay fitted in, and those
        only other robots kept from a path (the map does not block them; the robots may have left by then)."""
        planner = self.planner
        trajs, failed = planner.plan_all(goals, static, standing)
        stuck: list[str] = []
        for attempt in range(3):
            sched, bad = planner.schedule(trajs)
            if not bad or attempt == 2:
                break
            # A robot no start delay can fit in first tries a detour around where the others will stand;
            # failing that, one around where they stand now, and it goes first (its goal may lie beyond the
            # others' goals, so it must get there before they do).
            first = []
            for name in bad:
                movers = {n: goals[n] for n in trajs}
                detour = planner.detour(name, movers, static, standing)
                if detour is None:
                    detour = planner.detour(name, movers, static, standing, around="starts")
                    first += [name] if detour is not None else []
                if detour is not None:
                    trajs[name] = detour
            trajs = {**{n: trajs[n] for n in first}, **{n: t for n, t in trajs.items() if n not in first}}
            sched, bad = planner.schedule(trajs)
            if not bad:
                break
            # Then it stays where it is. The robots before it were planned as if it would leave: plan them all
            # again around it (it is an obstacle now), and schedule again.
            stuck += bad
            for name in bad:
                self._event("no-schedule", name)
            static += tuple(self.by_name[n] for n in bad)
            trajs, more = planner.plan_all({n: goals[n] for n in trajs if n not in bad}, static, standing)
            failed += more
        for name in bad:
            self._event("no-schedule", name)
        waiting = stuck + bad + [n for n in failed if n not in planner.no_path and n not in stuck + bad]
        return sched, failed + stuck + bad, waiting

    def _drive(self, trajs: dict) -> list[str]:
        """Step the world until every robot of `trajs` (scheduled trajectories) is at its goal; returns those
        that did not get there. The guard brakes a robot along its path when a standing robot is within its
        braking distance ahead, and holds it (an emergency stop) if the next step would bump one; a path the new
        map blocks is braked along and planned again at rest."""
        spec, world, planner = self.spec, self.world, self.planner
        failed: list[str] = []
        next_capture = world.t + spec.capture_period_s
        waited: dict[str, float] = {}
        held: set[str] = set()  # robots the guard holds now
        braking: set[str] = set()  # robots braking to replan at rest

        def replan(name: str) -> None:
            """From where the robot stands, around the robots standing now; it keeps its goal."""
            r = self.by_name[name]
            new = planner.plan(r, r.goal, tuple(o for o in self.robots if o.name not in trajs and o is not r))
            if new is None:
                failed.append(name)
                planner.no_path.add(name)
                self._event("no-path", name, why=planner.why_not())
                return
            sched, bad = planner.schedule({name: new}, moving=trajs)
            trajs.update(sched)
            failed.extend(bad)
            if bad:
                self._event("no-schedule", name)

        while trajs:
            world.t += spec.step_s
            t0 = time.perf_counter()
            stopped, finished = [], {}
            for name, traj in list(trajs.items()):
                r = self.by_name[name]
                standing = [o for o in self.robots if o.name not in trajs]
                if name not in braking and name not in held and \
                        bump_ahead(r, traj, world.t - spec.step_s, standing, acceleration=spec.acceleration,
                                   step_s=spec.step_s, robot_margin=spec.robot_margin):
                    # another robot is where this one could no longer stop short of it; it brakes along its
                    # path (a_max) and, at rest, plans again around the robots standing then
                    traj = trajs[name] = braking_trajectory(traj, world.t - spec.step_s, spec.acceleration)
                    braking.add(name)
                    self._event("guard-brake", name)
                q = np.asarray(traj.value(min(world.t, traj.end_time())), float)
                if would_bump(r, q, self.robots, spec.robot_margin):  # the last resort: the trajectory waits
                    if name not in held:
                        held.add(name)
                        dq = traj.value(world.t - spec.step_s) - traj.value(world.t - 2 * spec.step_s)
                        if np.linalg.norm(dq[:-1]) > 1e-9:  # it was driving: an emergency stop, at once
                            self.emergency_stops += 1
                            self._event("guard-stop", name)
                    trajs[name] = traj.delayed(spec.step_s)
                    waited[name] = waited.get(name, 0.0) + spec.step_s
                    if waited[name] > MAX_WAIT_S:
                        del trajs[name]
                        failed.append(name)
                        self._event("gave-up-waiting", name)
                    continue
                held.discard(name)
                if world.t >= traj.end_time():
                    finished[name] = traj
                    del trajs[name]
                    if name in braking:
                        stopped.append(name)
            # a robot that just arrived follows its ending to the goal; one the guard holds stands where it is held
            now = world.t
            world.simulate({**{n: Trajectory.hold(t.kind, t.value(now), now) if n in held else t
                               for n, t in trajs.items()}, **finished})
            for name in stopped:  # at rest after braking: plan again
                braking.discard(name)
                replan(name)
            self.on_step(trajs)
            world.check_collisions()
            self.timings.simulate += time.perf_counter() - t0
            if world.t >= next_capture - 1e-9:
                next_capture += spec.capture_period_s
                self.on_capture()
                obstacles = obstacle_points(self.map.occupied_centers(), self.map.resolution) if trajs else {}
                for name, traj in list(trajs.items()):
                    r = self.by_name[name]
                    if name in braking or not blocked_ahead(r, traj, world.t, obstacles[r.kind], self.map.resolution):
                        continue
                    # The new map blocks the path: brake along it (a_max) and replan at rest, unless braking
                    # itself comes too close; then it stops at once.
                    brake = braking_trajectory(traj, world.t, spec.acceleration)
                    if brake.polynomial is not None and \
                            not blocked_ahead(r, brake, world.t, obstacles[r.kind], self.map.resolution):
                        trajs[name] = brake
                        braking.add(name)
                        self._event("brake-to-replan", name)
                        continue
                    self._event("replan", name)
                    if brake.polynomial is not None:
                        self.emergency_stops += 1
                    del trajs[name]
                    replan(name)
            if world.t > spec.max_sim_time_s:
                self.out_of_time = True
                failed += list(trajs)  # they did not get there
                break
        return failed

    def _draw_paths(self, trajs: dict) -> None:
        """Meshcat: each moving robot's planned path as a line (ground paths just above the floor)."""
        from pydrake.geometry import Rgba
        self.meshcat.Delete("/twin/paths")
        for name, traj in trajs.items():
            Q = traj.values(np.linspace(traj.start_time(), traj.end_time(), 200))
            P = np.column_stack([Q[:, :2], np.full(len(Q), 0.03)]) if traj.kind == "ground" else Q[:, :3]
            self.meshcat.SetLine(f"/twin/paths/{name}", P.T, 2.0, Rgba(0.95, 0.5, 0.1, 1.0))
