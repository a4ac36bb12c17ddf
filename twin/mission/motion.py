"""The fleet's motion in the closed loop: plan on the map, deconflict, and drive the simulated robots there.

`FleetMotion.move(goals)` plans every robot's path on the current OctoMap (`motion/planner.py`, the robots that
stay as obstacles), schedules start delays that keep the robots apart (`motion/deconflict.py`), and steps the
`World` until they arrive: capturing every capture period (the loop's `on_capture`), braking and replanning a
robot whose path the new map blocks or a standing robot is in, and letting the loop inject faults (`on_step`).
It returns the robots that could not get there; it reads the map and never writes it.
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial import cKDTree

from ..motion.deconflict import prioritised_schedule, robot_distance, robot_distances
from ..motion.planner import MapWorld, plan_path
from ..motion.trajectory import Trajectory, braking_trajectory, trapezoid_trajectory
from ..plant.bodies import ROBOT_RADIUS
from .world import FleetRobot

MAX_WAIT_S = 30.0  # s: a robot the guard holds longer than this gives up its goal


def goal_cycle(goals: dict, blocks) -> list[str]:
    """Robots of `goals` each of whose goal is where the next one stands (`blocks(a, b)`: a's goal is too near b
    now), the last one's where the first stands: [] if there is no such cycle. No start delay resolves one."""
    succ = {a: [b for b in goals if b != a and blocks(a, b)] for a in goals}
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(a: str) -> list[str]:
        state[a] = 1
        path.append(a)
        for b in succ[a]:
            if state.get(b) == 1:
                return path[path.index(b):]
            if b not in state and (cycle := visit(b)):
                return cycle
        state[a] = 2
        path.pop()
        return []

    for a in goals:
        if a not in state and (cycle := visit(a)):
            return cycle
    return []


class FleetMotion:
    """Motion of the `world`'s robots on `occ_map` (read only). `apart_rule` keeps goals and standing robots
    apart (`pipeline3d.KeepApart`); `on_capture()` and `on_step(trajs)` are the loop's (sense and map; faults);
    `homes` (robot -> its start) are the first places a robot may wait to break a cycle of goals;
    `meshcat`, when given, shows each move's paths."""

    def __init__(self, problem, world, occ_map, *, rng, events: list, timings, apart_rule, on_capture, on_step,
                 homes: dict, meshcat=None):
        self.problem, self.spec, self.world, self.map = problem, problem.scenario.mission, world, occ_map
        self.rng, self.events, self.timings, self._apart_rule = rng, events, timings, apart_rule
        self.on_capture, self.on_step, self.meshcat = on_capture, on_step, meshcat
        self.robots, self.homes = world.robots, homes  # homes: the starts (free, apart from each other)
        self._by_name = {r.name: r for r in self.robots}
        self._world = None
        self._worlds: dict = {}
        self.no_path: set[str] = set()  # robots of the current move for which no path was found
        self.emergency_stops = 0  # stops not time-parameterised (the guard, or a block too near to brake for)
        self.out_of_time = False  # a move ran past mission.max_sim_time_s
        self.live = meshcat is not None

    def planning_world(self, static: tuple = ()) -> MapWorld:
        """The planning world of the current map revision, with the bodies of the `static` robots (those that
        do not move now) as obstacles; rebuilt only when either changed."""
        key = (self.map.revision, tuple((r.name, tuple(np.round(r.q[:3], 3))) for r in static))
        cache = self._worlds
        if key not in cache:
            t0 = time.perf_counter()
            lo = np.min([t.lower[:2] for t in self.problem.types], axis=0)
            hi = np.max([t.upper[:2] for t in self.problem.types], axis=0)
            z_hi = max([t.upper[2] for t in self.problem.types if t.kind == "aerial"] + [1.0])
            occupied = self.map.occupied_centers()
            # a standing robot's body, grown so that with the planner's clearance a moving robot keeps the
            # robot margin from it
            grow = {k: max(0.0, self.spec.robot_margin - self.clearance(k)) for k in ("ground", "aerial")
                    if any(t.kind == k for t in self.problem.types)}
            bodies = [(r.kind, [r.q[0], r.q[1], 0.0] if r.kind == "ground" else r.q[:3], grow) for r in static]
            # A world holds two SceneGraphs whose collision filters grow as the square of the boxes (GBs at
            # 2,000 boxes): keep the worlds of this map revision only, two at most.
            for k in [k for k in cache if k[0] != self.map.revision]:
                del cache[k]
            if len(cache) >= 2:
                cache.clear()
            self._world = None
            cache[key] = MapWorld(occupied, self.map.resolution, bounds_lo=np.array([lo[0], lo[1], 0.0]),
                                  bounds_hi=np.array([hi[0], hi[1], z_hi + 0.5]), bodies=bodies)
            self.timings.plan += time.perf_counter() - t0
        self._world = cache[key]
        return self._world

    def plan(self, r: FleetRobot, goal: np.ndarray, static: tuple = (), *, samples_factor: int = 1):
        t0 = time.perf_counter()
        dims = 2 if r.kind == "ground" else 3
        world = self.planning_world(static)
        # the PRM's batch limit ends a search, not the clock: a timeout would make runs depend on the load
        path = plan_path(world, r.kind, r.q[:dims], goal[:dims], clearance=r.spec.clearance, rng=self.rng,
                         z_bounds=None if r.kind == "ground" else r.spec.z_bounds, timeout_s=1e9,
                         samples=samples_factor * (600 if dims == 2 else 1500))
        traj = None
        if path is not None:
            speed = self.spec.ground_speed if r.kind == "ground" else self.spec.aerial_speed
            traj = trapezoid_trajectory(path, v_max=speed, a_max=self.spec.acceleration, yaw_start=float(r.q[-1]),
                                        yaw_goal=float(goal[-1]), yaw_rate_max=math.radians(self.spec.yaw_rate_deg),
                                        t0=self.world.t)
        self.timings.plan += time.perf_counter() - t0
        return traj

    def _blocked_ahead(self, r: FleetRobot, traj, tree) -> bool:
        """Does the rest of the trajectory come closer to a mapped obstacle's surface than the robot's body + half
        its clearance?"""
        if tree is None:
            return False
        ts = np.arange(self.world.t, traj.end_time(), 0.1)
        if not len(ts):
            return False
        Q = np.array([traj.value(t) for t in ts])
        # voxel centres lie half a voxel inside the surface they stand for
        need = ROBOT_RADIUS[r.kind] + 0.5 * r.spec.clearance + 0.5 * self.map.resolution
        if r.kind == "ground":
            P = np.column_stack([Q[:, :2], np.full(len(Q), 0.3)])
            d, _ = tree.query(P, distance_upper_bound=need + 0.3)
            return bool(np.any(d < need))
        d, _ = tree.query(Q[:, :3], distance_upper_bound=need)
        return bool(np.any(d < need))

    def _obstacle_trees(self):
        """KD-trees of the mapped obstacles as each robot kind sees them (ground robots ignore the floor and
        anything above their body)."""
        occ = self.map.occupied_centers()
        res = self.map.resolution
        ground = occ[(occ[:, 2] > 0.05 + 0.5 * res) & (occ[:, 2] < 0.6 + res)]
        return {"ground": cKDTree(ground) if len(ground) else None, "aerial": cKDTree(occ) if len(occ) else None}

    def _parker(self, goals: dict) -> tuple[str, np.ndarray] | None:
        """A robot of a cycle of `goals` and a place where it can wait: its home, else a free place on the map
        0.8-1.6 m from where it stands, apart from every other robot and goal. None when there is no cycle or
        no such place."""
        by_name, apart = self._by_name, self._apart_rule.kinds_apart
        cycle = goal_cycle(goals, lambda a, b: not apart(by_name[a].kind, goals[a], by_name[b].kind, by_name[b].q))
        for name in cycle:
            r = by_name[name]
            around = [np.concatenate([r.q[:2] + d * np.array([math.cos(a), math.sin(a)]), r.q[2:]])
                      for d in (0.8, 1.2, 1.6) for a in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
            for place in [self.homes[name]] + around:
                if all(apart(r.kind, place, o.kind, o.q) for o in self.robots if o is not r) and \
                        all(apart(r.kind, place, by_name[n].kind, g) for n, g in goals.items() if n != name) and \
                        self.planning_world().free(r.kind, place):
                    self.events.append({"t": round(self.world.t, 2), "event": "goal-cycle", "robots": cycle,
                                        "waits": name, "at": [round(float(v), 3) for v in place]})
                    return name, place
        return None

    def _plan_all(self, goals: dict, static: tuple, standing: tuple = ()) -> tuple[dict, list]:
        """A trajectory for each robot of `goals` (in order) on the map, with the `static` robots as obstacles;
        a path that crosses where another robot of `goals` will stand for good, or a `standing` robot (one at
        its goal already) stands, is planned around those places when it can be. Returns ({name: traj},
        failed)."""
        by_name = self._by_name
        trajs, failed = {}, []
        ends = {n: self._standing_at(n, g) for n, g in goals.items()}  # the robots where they will end
        for name, goal in goals.items():
            r = by_name[name]
            r.goal = np.asarray(goal, float)
            others = tuple(e for n, e in ends.items() if n != name) + tuple(standing)
            traj = self.plan(r, r.goal, static)
            avoid: tuple = ()
            for _ in range(2):  # around the robots it would pass, then around any the new path passes
                crossed = self._crossed(r.kind, traj, [o for o in others if o not in avoid]) \
                    if traj is not None else ()
                if not crossed:
                    break
                avoid += crossed
                traj = self.plan(r, r.goal, static + avoid) or traj
            if traj is None:
                failed.append(name)
                why = getattr(self._world.last_stats, "result", "")
                dead = tuple(o for o in static if not o.alive)
                if static and self.plan(r, r.goal) is not None and not (dead and self.plan(r, r.goal, dead)
                                                                         is None):
                    why += ", other robots in the way"  # working robots move on: the pose stays feasible
                else:
                    self.no_path.add(name)  # the map or a failed robot blocks it for good
                static += (r,)  # it stays where it is: an obstacle for the robots planned after it
                ends.pop(name)
                self.events.append({"t": round(self.world.t, 2), "event": "no-path", "robot": name, "why": why})
            else:
                trajs[name] = traj
        return trajs, failed

    def _standing_at(self, name: str, q) -> FleetRobot:
        """Robot `name` as it will stand at q (an obstacle for planning, not the robot itself)."""
        r = self._by_name[name]
        return FleetRobot(name, r.kind, r.spec, r.robot, np.asarray(q, float))

    def _detour(self, name: str, goals: dict, static: tuple, standing: tuple = (), *, around: str = "ends"):
        """A path for robot `name`, which no start delay could fit in, around where the other robots of `goals`
        end (`around="ends"`) or start (`"starts"`), and the `standing` ones; a denser roadmap than a first plan
        (the gaps between standing robots are narrow). None if there is none."""
        by_name = self._by_name
        r = by_name[name]
        if around == "ends":
            others = [self._standing_at(n, g) for n, g in goals.items() if n != name]
        else:
            others = [by_name[n] for n in goals if n != name]
        return self.plan(r, r.goal, static + tuple(others) + tuple(standing), samples_factor=4)

    def move(self, goals: dict[str, np.ndarray], *, one_by_one: bool = True, break_cycles: bool = True) -> list[str]:
        """Drive/fly the robots to `goals` (robot -> params) at once; returns the robots that could not get there.
        Captures every capture period, replans a robot whose path the new map blocks, injects faults. Robots
        that could not be scheduled with the others then go one at a time (`one_by_one`), each around the
        others where they stand: slower, but a tight formation that must reshuffle gets there. A cycle of goals
        (each where the next robot stands, `goal_cycle`) is broken first: one of its robots waits aside
        (`_parker`) while the others move, then goes (`break_cycles`)."""
        by_name = self._by_name
        if break_cycles:
            wait = self._parker(goals)
            if wait is not None:
                parker, place = wait
                failed = self.move({**goals, parker: place}, one_by_one=one_by_one, break_cycles=False)
                return [n for n in failed if n != parker] + \
                    self.move({parker: goals[parker]}, one_by_one=one_by_one, break_cycles=False)
        there = {n for n, g in goals.items() if np.allclose(by_name[n].q, g, atol=1e-3)}
        static = tuple(r for r in self.robots if r.name not in goals)  # parked robots are obstacles
        # robots at their goals already stay: paths keep off them where they can (exactly: the schedule)
        standing = tuple(by_name[n] for n in there)
        goals = {n: g for n, g in goals.items() if n not in there}
        trajs, failed = self._plan_all(goals, static, standing)
        stuck: list[str] = []
        for attempt in range(3):
            sched, bad = self._schedule(trajs, [])
            if not bad or attempt == 2:
                break
            # A robot no start delay can fit in first tries a detour around where the others will stand;
            # failing that, one around where they stand now, and it goes first (its goal may lie beyond the
            # others' goals, so it must get there before they do).
            first = []
            for name in bad:
                movers = {n: goals[n] for n in trajs}
                detour = self._detour(name, movers, static, standing)
                if detour is None:
                    detour = self._detour(name, movers, static, standing, around="starts")
                    first += [name] if detour is not None else []
                if detour is not None:
                    trajs[name] = detour
            trajs = {**{n: trajs[n] for n in first}, **{n: t for n, t in trajs.items() if n not in first}}
            sched, bad = self._schedule(trajs, [])
            if not bad:
                break
            # Then it stays where it is. The robots before it were planned as if it would leave: plan them all
            # again around it (it is an obstacle now), and schedule again.
            stuck += bad
            for name in bad:
                self.events.append({"t": round(self.world.t, 2), "event": "no-schedule", "robot": name})
            static += tuple(by_name[n] for n in bad)
            trajs, more = self._plan_all({n: goals[n] for n in trajs if n not in bad}, static, standing)
            failed += more
        for name in bad:
            self.events.append({"t": round(self.world.t, 2), "event": "no-schedule", "robot": name})
        trajs = sched
        # they may go one by one after the others: those no delay fitted in, and those only other robots
        # kept from a path (the map does not block them; the robots may have left by then)
        waiting = stuck + bad + [n for n in failed if n not in self.no_path and n not in stuck + bad]
        failed += stuck + bad
        if self.live:
            self._draw_paths(trajs)
        next_capture = self.world.t + self.spec.capture_period_s
        waited: dict[str, float] = {}
        held: set[str] = set()  # robots the guard holds now
        braking: set[str] = set()  # robots braking to replan at rest

        def replan(name: str) -> None:
            """From where the robot stands, around the robots standing now; it keeps its goal."""
            r = by_name[name]
            now_static = tuple(o for o in self.robots if o.name not in trajs and o is not r)
            new = self.plan(r, r.goal, now_static)
            if new is None:
                failed.append(name)
                self.no_path.add(name)
                self.events.append({"t": round(self.world.t, 2), "event": "no-path", "robot": name,
                                    "why": getattr(self._world.last_stats, "result", "")})
            else:
                sched, bad = self._schedule({name: new}, [], moving=trajs)
                trajs.update(sched)
                failed.extend(bad)
                if bad:
                    self.events.append({"t": round(self.world.t, 2), "event": "no-schedule", "robot": name})

        while trajs:
            self.world.t += self.spec.step_s
            t0 = time.perf_counter()
            stopped, finished = [], {}
            for name, traj in list(trajs.items()):
                r = by_name[name]
                standing = [o for o in self.robots if o.name not in trajs]
                if name not in braking and name not in held and \
                        self._bump_ahead(r, traj, self.world.t - self.spec.step_s, standing):
                    # the guard: another robot is where this one could no longer stop short of it; it brakes
                    # along its path (a_max) and, at rest, plans again around the robots standing then
                    traj = trajs[name] = braking_trajectory(traj, self.world.t - self.spec.step_s, self.spec.acceleration)
                    braking.add(name)
                    self.events.append({"t": round(self.world.t, 2), "event": "guard-brake", "robot": name})
                q = np.asarray(traj.value(min(self.world.t, traj.end_time())), float)
                if self._would_bump(r, q):  # the last resort: wait here, the trajectory slides in time
                    if name not in held:
                        held.add(name)
                        dq = traj.value(self.world.t - self.spec.step_s) - traj.value(self.world.t - 2 * self.spec.step_s)
                        if np.linalg.norm(dq[:-1]) > 1e-9:  # it was driving: an emergency stop, at once
                            self.emergency_stops += 1
                            self.events.append({"t": round(self.world.t, 2), "event": "guard-stop", "robot": name})
                    trajs[name] = traj.delayed(self.spec.step_s)
                    waited[name] = waited.get(name, 0.0) + self.spec.step_s
                    if waited[name] > MAX_WAIT_S:
                        del trajs[name]
                        failed.append(name)
                        self.events.append({"t": round(self.world.t, 2), "event": "gave-up-waiting", "robot": name})
                    continue
                held.discard(name)
                if self.world.t >= traj.end_time():
                    finished[name] = traj
                    del trajs[name]
                    if name in braking:
                        stopped.append(name)
            # a robot that just arrived follows its ending to the goal; one the guard holds stands where it is held
            now = self.world.t
            self.world.simulate({**{n: Trajectory.hold(t.kind, t.value(now), now) if n in held else t
                                    for n, t in trajs.items()}, **finished})
            for name in stopped:  # at rest after braking: plan again
                braking.discard(name)
                replan(name)
            self.on_step(trajs)
            self.world.check_collisions()
            self.timings.simulate += time.perf_counter() - t0
            if self.world.t >= next_capture - 1e-9:
                next_capture += self.spec.capture_period_s
                self.on_capture()
                trees = self._obstacle_trees()
                for name, traj in list(trajs.items()):
                    r = by_name[name]
                    if name in braking or not self._blocked_ahead(r, traj, trees[r.kind]):
                        continue
                    # The new map blocks the path: brake along it (a_max) and replan at rest, unless braking
                    # itself comes too close; then it stops at once.
                    brake = braking_trajectory(traj, self.world.t, self.spec.acceleration)
                    if brake.polynomial is not None and not self._blocked_ahead(r, brake, trees[r.kind]):
                        trajs[name] = brake
                        braking.add(name)
                        self.events.append({"t": round(self.world.t, 2), "event": "brake-to-replan", "robot": name})
                        continue
                    self.events.append({"t": round(self.world.t, 2), "event": "replan", "robot": name})
                    if brake.polynomial is not None:
                        self.emergency_stops += 1
                    del trajs[name]
                    replan(name)
            if self.world.t > self.spec.max_sim_time_s:
                self.out_of_time = True
                failed += list(trajs)  # they did not get there
                break
        self.on_capture()
        if one_by_one and waiting and not self.out_of_time:
            for _ in range(2):  # two passes: one robot's move may free another's way
                progress = False
                for name in list(waiting):
                    r = by_name[name]
                    if r.alive and name not in self.no_path and not self.move({name: goals[name]}, one_by_one=False):
                        waiting.remove(name)
                        failed.remove(name)
                        progress = True
                        self.events.append({"t": round(self.world.t, 2), "event": "moved-alone", "robot": name})
                if not progress or not waiting:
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

    def _crossed(self, kind: str, traj, robots) -> tuple:
        """The `robots` (standing still) that the trajectory comes within the robot margin of."""
        if not robots:
            return ()
        Q = traj.values(np.arange(traj.start_time(), traj.end_time() + 0.2, 0.2))
        return tuple(o for o in robots
                     if robot_distances(kind, Q, o.kind, o.q[None]).min() < self.spec.robot_margin)

    def _bump_ahead(self, r: FleetRobot, traj, t: float, standing) -> bool:
        """Would r, going on along `traj` from t for as long as braking takes (v / a_max, and a step to see it),
        come within `_would_bump`'s distance of one of the `standing` robots? (The schedule keeps it from the
        moving ones.)"""
        v = float(np.linalg.norm(traj.derivative(t, 1)[:-1]))
        if v < 1e-6:
            return False
        horizon = v / self.spec.acceleration + 2 * self.spec.step_s
        Q = traj.values(np.arange(t, t + horizon, self.spec.step_s) + self.spec.step_s)
        guard = 0.5 * self.spec.robot_margin
        for o in standing:
            if o is not r:
                d = robot_distances(r.kind, Q, o.kind, o.q[None])
                if d.min() < guard and d.min() < robot_distance(r.kind, r.q, o.kind, o.q) - 1e-9:
                    return True
        return False

    def _would_bump(self, r: FleetRobot, q: np.ndarray) -> bool:
        """Would this step bring robot r closer than half the robot margin to another robot (and closer than it
        is now)? The schedule prevents that; this guard covers what the schedule did not foresee (a robot that
        stopped to replan, or one that could not be scheduled and stays)."""
        guard = 0.5 * self.spec.robot_margin
        for o in self.robots:
            if o is r:
                continue
            d_new = robot_distance(r.kind, q, o.kind, o.q)
            if d_new < guard and d_new < robot_distance(r.kind, r.q, o.kind, o.q) - 1e-9:
                return True
        return False

    def _schedule(self, trajs: dict, failed: list, moving: dict | None = None):
        """Prioritised deconfliction: robots already moving keep their trajectories and go first."""
        moving = moving or {}
        order = dict(moving)
        order.update(trajs)
        kinds = {r.name: r.kind for r in self.robots}
        static = {r.name: r.q for r in self.robots if r.name not in order}
        sched, bad = prioritised_schedule(order, kinds, static, margin=self.spec.robot_margin,
                                          dt=self.spec.step_s, reorder=not moving)  # moving ones keep priority
        return ({k: v for k, v in sched.items() if k in trajs and k not in bad},
                failed + [b for b in bad if b in trajs])

    def clearance(self, kind: str) -> float:
        return self._apart_rule.clearance[kind]  # the largest of that kind's fleet entries

    def keep_off(self, kind: str) -> float:
        """How far a robot's body stays from a standing robot's body in the planning world: the robot margin
        (or the moving robot's clearance, if larger), and half a voxel of rounding."""
        return max(self.spec.robot_margin, self.clearance(kind)) + 0.5 * self.map.resolution

