"""Plans for the fleet on the map: paths around the robots that stay, start delays that keep the movers apart,
and cycles of goals broken.

`FleetPlanner` reads the OctoMap (never writes it) and the robots' states; it does not move anything.
`FleetMotion` (motion.py) asks it for trajectories and drives them in the `World`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..motion.collision import MapWorld
from ..motion.deconflict import prioritised_schedule, robot_distances
from ..motion.planner import plan_path
from ..motion.trajectory import trapezoid_trajectory
from .world import FleetRobot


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


class FleetPlanner:
    """Trajectories for the `world`'s robots on `occ_map` (read only). `apart_rule` keeps goals and standing
    robots apart (`pipeline3d.KeepApart`); `homes` (robot -> its start, free and apart) are the first places a
    robot may wait to break a cycle of goals. `no_path` collects the robots the map (or a failed robot) blocks
    for good, until the loop clears it."""

    def __init__(self, problem, world, occ_map, *, rng, events: list, timings, apart_rule, homes: dict):
        self.problem, self.spec, self.world, self.map = problem, problem.scenario.mission, world, occ_map
        self.rng, self.events, self.timings, self.apart_rule = rng, events, timings, apart_rule
        self.robots, self.homes = world.robots, homes
        self.by_name = {r.name: r for r in self.robots}
        self._world = None
        self._worlds: dict = {}
        self.no_path: set[str] = set()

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
            # a standing robot's body, grown so that with the planner's clearance a moving robot keeps the
            # robot margin from it
            grow = {k: max(0.0, self.spec.robot_margin - self.clearance(k)) for k in ("ground", "aerial")
                    if any(t.kind == k for t in self.problem.types)}
            bodies = [(r.kind, [r.q[0], r.q[1], 0.0] if r.kind == "ground" else r.q[:3], grow) for r in static]
            # keep the worlds of this map revision only, two at most (each holds the map's boxes twice)
            for k in [k for k in cache if k[0] != self.map.revision]:
                del cache[k]
            if len(cache) >= 2:
                cache.clear()
            self._world = None
            cache[key] = MapWorld(self.map.occupied_centers(), self.map.resolution,
                                  bounds_lo=np.array([lo[0], lo[1], 0.0]),
                                  bounds_hi=np.array([hi[0], hi[1], z_hi + 0.5]), bodies=bodies)
            self.timings.plan += time.perf_counter() - t0
        self._world = cache[key]
        return self._world

    def why_not(self) -> str:
        """The last search's verdict ("no path", "lattice", ...), for the events."""
        return getattr(self._world.last_stats, "result", "")

    def plan(self, r: FleetRobot, goal: np.ndarray, static: tuple = (), *, samples_factor: int = 1):
        """A time-parameterised path from where r stands to `goal` around the `static` robots, or None."""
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

    def aside(self, r: FleetRobot, avoid) -> np.ndarray | None:
        """A place where robot r can wait out of the way: its home, else a free place on the map 0.8-2.4 m from
        where it stands within its type's bounds, apart from every (kind, q) of `avoid` (other robots, goals).
        None if there is none."""
        apart = self.apart_rule.kinds_apart
        t = next(t for t in self.problem.types if t.spec is r.spec)
        around = [np.concatenate([r.q[:2] + d * np.array([math.cos(a), math.sin(a)]), r.q[2:]])
                  for d in (0.8, 1.2, 1.6, 2.4) for a in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
        around = [p for p in around if np.all(p[:-1] >= t.lower[:-1]) and np.all(p[:-1] <= t.upper[:-1])]
        for place in [self.homes[r.name]] + around:
            if all(apart(r.kind, place, kind, q) for kind, q in avoid) and self.planning_world().free(r.kind, place):
                return place
        return None

    def parkers(self, goals: dict) -> dict[str, np.ndarray]:
        """One robot of each cycle of `goals` and a place where it can wait (`aside`: apart from every other
        robot and goal), {name: place}. Each parked robot's goal becomes its place, which breaks its cycle; a
        cycle none of whose robots has such a place stays, and its robots are left out of later searches."""
        by_name, apart = self.by_name, self.apart_rule.kinds_apart
        goals, parked, hopeless = dict(goals), {}, set()
        while cycle := goal_cycle({n: g for n, g in goals.items() if n not in hopeless},
                                  lambda a, b: not apart(by_name[a].kind, goals[a], by_name[b].kind, by_name[b].q)):
            for name in cycle:
                r = by_name[name]
                avoid = [(o.kind, o.q) for o in self.robots if o is not r] + \
                    [(by_name[n].kind, g) for n, g in goals.items() if n != name]
                place = self.aside(r, avoid)
                if place is not None:
                    self.events.append({"t": round(self.world.t, 2), "event": "goal-cycle", "robots": cycle,
                                        "waits": name, "at": [round(float(v), 3) for v in place]})
                    parked[name] = goals[name] = place
                    break
            else:
                hopeless.update(cycle)
        return parked

    def plan_all(self, goals: dict, static: tuple, standing: tuple = ()) -> tuple[dict, list]:
        """A trajectory for each robot of `goals` (in order) on the map, with the `static` robots as obstacles;
        a path that crosses where another robot of `goals` will stand for good, or a `standing` robot (one at
        its goal already) stands, is planned around those places when it can be. Returns ({name: traj},
        failed)."""
        trajs, failed = {}, []
        ends = {n: self.standing_at(n, g) for n, g in goals.items()}  # the robots where they will end
        for name, goal in goals.items():
            r = self.by_name[name]
            r.goal = np.asarray(goal, float)
            others = tuple(e for n, e in ends.items() if n != name) + tuple(standing)
            traj = self.plan(r, r.goal, static)
            avoid: tuple = ()
            for _ in range(2):  # around the robots it would pass, then around any the new path passes
                crossed = self.crossed(r.kind, traj, [o for o in others if o not in avoid]) \
                    if traj is not None else ()
                if not crossed:
                    break
                avoid += crossed
                traj = self.plan(r, r.goal, static + avoid) or traj
            if traj is None:
                failed.append(name)
                why = self.why_not()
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

    def standing_at(self, name: str, q) -> FleetRobot:
        """Robot `name` as it will stand at q (an obstacle for planning, not the robot itself)."""
        r = self.by_name[name]
        return FleetRobot(name, r.kind, r.spec, r.robot, np.asarray(q, float))

    def detour(self, name: str, goals: dict, static: tuple, standing: tuple = (), *, around: str = "ends"):
        """A path for robot `name`, which no start delay could fit in, around where the other robots of `goals`
        end (`around="ends"`) or start (`"starts"`), and the `standing` ones; a denser roadmap than a first plan
        (the gaps between standing robots are narrow). None if there is none."""
        r = self.by_name[name]
        if around == "ends":
            others = [self.standing_at(n, g) for n, g in goals.items() if n != name]
        else:
            others = [self.by_name[n] for n in goals if n != name]
        return self.plan(r, r.goal, static + tuple(others) + tuple(standing), samples_factor=4)

    def crossed(self, kind: str, traj, robots) -> tuple:
        """The `robots` (standing still) that the trajectory comes within the robot margin of."""
        if not robots:
            return ()
        Q = traj.values(np.arange(traj.start_time(), traj.end_time() + 0.2, 0.2))
        return tuple(o for o in robots
                     if robot_distances(kind, Q, o.kind, o.q[None]).min() < self.spec.robot_margin)

    def schedule(self, trajs: dict, moving: dict | None = None) -> tuple[dict, list]:
        """Prioritised deconfliction (`prioritised_schedule`): start delays for `trajs`; robots already
        `moving` keep their trajectories and go first. Returns (scheduled trajs, robots no delay fits in)."""
        moving = moving or {}
        order = {**moving, **trajs}
        kinds = {r.name: r.kind for r in self.robots}
        static = {r.name: r.q for r in self.robots if r.name not in order}
        sched, bad = prioritised_schedule(order, kinds, static, margin=self.spec.robot_margin,
                                          dt=self.spec.step_s, reorder=not moving)  # moving ones keep priority
        return {k: v for k, v in sched.items() if k in trajs and k not in bad}, [b for b in bad if b in trajs]

    def clearance(self, kind: str) -> float:
        return self.apart_rule.clearance[kind]  # the largest of that kind's fleet entries

    def keep_off(self, kind: str) -> float:
        """How far a robot's body stays from a standing robot's body in the planning world: the robot margin
        (or the moving robot's clearance, if larger), and half a voxel of rounding."""
        return max(self.spec.robot_margin, self.clearance(kind)) + 0.5 * self.map.resolution
