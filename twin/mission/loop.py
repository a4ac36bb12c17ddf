"""The digital twin's closed loop in an initially unknown environment (Sec. VI-B, VII; `twin run --map unknown`).

The Drake simulation plays the real world: one Simulator advances the fleet, each robot's joints driven along
its planned trajectory by a controller (`World`), their RgbdSensors render depth images of the
true scene, and those images (with Kinect noise) are the only way the fleet learns the environment. The loop is the paper's:

1. every robot captures where it starts (a turn on the spot), then one robot goes to the virtual camera's
   position and acquires an initial model;
2. CC runs `mission.cc_iterations` iterations on the map (region samples and occluders from the OctoMap);
3. the robots drive and fly to the best layout (least travel within each type), capturing all the way; a path
   the updated map shows blocked is replanned, an unreachable goal is marked infeasible for the optimiser;
4. repeat until NPDE < target, no improvement over `optimiser.patience` iterations, or the round/time limits.

Unknown space: transparent for visibility (samples only lie on mapped surfaces, occluders are mapped ones) and
free for placement and motion, because the robots look where they go and replan as the map grows (a robot
that saw nothing could not move at all under the conservative rule). The ground robots also carry a planar
laser scanner, as the paper's do: the Kinect sees nothing nearer than 0.5 m nor beside its 62° view, and a
robot turning past a box corner it never saw would graze it. Collisions are counted against the true geometry
at every simulation step, so this choice is measured, not assumed.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..perception.octomap_map import OccupancyMap
from ..perception.quality import map_quality
from ..pipeline import npde_on
from ..pipeline3d import KeepApart, Problem3D, out_of_sample_npde3d, robot_start
from ..placement.result import PlacedSensor, score_layout
from ..placement.species import RobotCamera
from .exploration import Exploration
from .faults import Faults
from .motion import FleetMotion
from .placement_round import MissionError, PlacementRound
from .record import draw_map_view, map_classes
from .world import HOLD_TOL, FleetRobot, Timings, World, at_pose


import logging  # noqa: E402
# pydrake logs through Python's logging; SceneGraphCollisionChecker says "Allocating contexts" at every build
logging.getLogger("drake").setLevel(logging.WARNING)



class Mission:
    """One closed-loop run. `run()` returns the result record; `record()` gives it at any time (Ctrl-C)."""

    def __init__(self, problem: Problem3D, *, seed: int, initial_map: OccupancyMap | None = None,
                 map_label: str = "unknown", failures=(), meshcat=None, log=None, live: bool = False):
        self.problem, self.seed = problem, seed
        self.scenario = problem.scenario
        self.spec = problem.scenario.mission
        self.rng = np.random.default_rng([seed, 4])
        self.map = initial_map or OccupancyMap(self.spec.map_resolution, max_range=self._max_range())
        self.map_label = map_label
        self.log = log or (lambda *_: None)
        twin = problem.twin
        self.robots = []
        for r in twin.robots:
            q = robot_start(problem, r)
            if q is None:
                raise MissionError(f"robot {r.name} has no start pose: an unknown-map run needs fleet[].starts")
            self.robots.append(FleetRobot(r.name, r.type, r.spec, r, np.asarray(q, float)))
        self._home = {r.name: r.q.copy() for r in self.robots}  # the starts: free, and apart from each other
        self._by_name = {r.name: r for r in self.robots}
        self.t_wall0 = time.perf_counter()
        self.timings = Timings()
        self.events: list[dict] = []
        self.faults = Faults(failures, self.robots, events=self.events, log=self.log,
                             on_failure=lambda name: self.layout.pop(name, None))
        self.world = World(problem, self.robots, rng=self.rng, events=self.events, timings=self.timings)
        self.rounds: list[dict] = []
        self.history: list[list[float]] = []
        self.layout: dict[str, PlacedSensor] = {}  # robot -> the pose it holds in the layout
        self.complete = False
        self.stop_reason = ""
        self.meshcat = meshcat
        self.live = live and meshcat is not None
        # goals far enough apart for one robot to be planned with the other standing there (the planning world
        # has standing robots' exact shapes; 1 cm to spare), anywhere within HOLD_TOL of its pose: a robot that
        # stands that near holds it, and at the bare distance its neighbour could not make a 1 cm move
        self._apart_rule = KeepApart(self.scenario, extra=0.01 + HOLD_TOL)
        self.motion = FleetMotion(problem, self.world, self.map, rng=self.rng, events=self.events,
                                  timings=self.timings, apart_rule=self._apart_rule, on_capture=self._sense,
                                  on_step=self._inject_faults, homes=self._home,
                                  meshcat=meshcat if self.live else None)
        self.placement = PlacementRound(problem, self.map, self.world, self.motion, seed=seed,
                                        apart_rule=self._apart_rule, events=self.events, timings=self.timings)
        self.exploration = Exploration(problem, self.world, self.motion, self.placement, sense=self._sense,
                                       capture=self.capture, turn=self._turn, type_of=self._type_of,
                                       events=self.events, log=self.log)
        self._classes = None  # (sample points, Fig. 6 class) of the last evaluation on the map, for the view
        self._npde_map = 1.0
        self.visualizer = twin.visualizer
        if self.visualizer is not None:
            self.visualizer.StartRecording()

    @property
    def t(self) -> float:
        """Simulated time, the world's clock."""
        return self.world.t

    # --- the world's side: sensors and collisions -------------------------------------------------------
    def _max_range(self) -> float:
        return max(r.camera.range[1] for r in self.scenario.fleet)

    def _type_of(self, r: FleetRobot) -> RobotCamera:
        return next(t for t in self.problem.types if t.spec is r.spec)

    def capture(self, robots=None) -> None:
        """What the working robots measure now (`World.capture`) into the OctoMap (free space by rays)."""
        t0, rendering = time.perf_counter(), self.timings.simulate
        for points_W, origin_W in self.world.capture(robots, X_WC_of=lambda r: self._type_of(r).X_WC(r.q)):
            self.map.insert_cloud(points_W, origin_W)
        self.timings.map += time.perf_counter() - t0 - (self.timings.simulate - rendering)

    def _out_of_time(self) -> bool:
        """Did a move run past mission.max_sim_time_s? Then that is why the run stops."""
        if self.motion.out_of_time:
            self.stop_reason = "sim-time"
        return self.motion.out_of_time

    def _sense(self) -> None:
        self.capture()
        self._publish()

    def _publish(self) -> None:
        self.world.publish()
        if self.live:
            self.draw_map_view()

    def draw_map_view(self) -> None:
        """Meshcat: the map (`record.draw_map_view`) with every working robot's frustum."""
        draw_map_view(self.meshcat, self.map, self._classes, self._npde_map,
                      [(self._type_of(r).camera, self._type_of(r).X_WC(r.q)) for r in self.robots if r.alive])

    def _out_of_the_way(self, goals: dict) -> dict:
        """Robots the layout does not use stay, unless they stand where a layout robot must go: those wait aside
        (`FleetPlanner.aside`; their home may be the very place the goal needs)."""
        out = {}
        for p in self.robots:
            if not p.alive or p.name in goals:
                continue
            blocked = [n for n, g in goals.items() if not self._apart_rule.kinds_apart(self._by_name[n].kind, g,
                                                                                        p.kind, p.q)]
            if not blocked:
                continue
            avoid = [(self._by_name[n].kind, g) for n, g in {**goals, **out}.items()] + \
                [(o.kind, o.q) for o in self.robots if o is not p and o.name not in goals and o.name not in out]
            place = self.motion.planner.aside(p, avoid)
            out[p.name] = self._home[p.name] if place is None else place  # no room aside: home, as before
            self.events.append({"t": round(self.t, 2), "event": "out-of-the-way", "robot": p.name,
                                "for": blocked[0], "at": [round(float(v), 3) for v in out[p.name]]})
        return out

    def _layout_after_move(self, goals: dict, unreachable: list) -> dict:
        """The robots that hold a layout pose after a move: those that reached their goals, and those of the
        previous layout still where it put them (no goal, or one they could not reach): they stand and see, and
        a pose that lost its robot must not take their coverage with it."""
        layout = {name: s for name, s in goals.items() if self._by_name[name].alive and name not in unreachable}
        for name, s in self.layout.items():
            r = self._by_name[name]
            if name not in layout and r.alive and at_pose(r.q, s.params):
                layout[name] = s
        return layout

    def _inject_faults(self, trajs: dict) -> None:
        self.faults.inject(self.t, trajs)

    def _turn(self, turns: dict) -> None:
        self.world.turn(turns, math.radians(self.spec.yaw_rate_deg))
        self._inject_faults({})

    def achieved(self, evaluator=None, *, everyone: bool = False) -> tuple[float, list[tuple[str, PlacedSensor]]]:
        """The NPDE of the layout the robots actually hold (true geometry by default) and its sensors; with
        `everyone`, of every working robot where it stands (unused ones see too)."""
        evaluator = evaluator or self.problem.evaluator
        placed = []
        names = [r.name for r in self.robots if r.alive] if everyone else self.layout
        for name in sorted(names):
            r = self._by_name[name]
            t = self._type_of(r)
            placed.append((name, PlacedSensor(t, r.q.copy())))
        return score_layout(evaluator, [s for _, s in placed]), placed

    # --- the loop ------------------------------------------------------------------------------------------
    def explore(self) -> None:
        """Alg. step 0 of Sec. VI-B (`Exploration`)."""
        self.exploration.run()

    def run(self) -> dict:
        o = self.scenario.optimiser
        self.log(f"mission: {len(self.robots)} robots, map {self.map_label}, seed {self.seed}")
        self.explore()
        self.placement.handle_failures()
        if self._out_of_time() or not any(r.alive for r in self.robots):
            self.stop_reason = self.stop_reason or "no robot left"
            self.complete = True
            return self.record()
        for k in range(self.spec.max_rounds):
            try:
                reps = self.placement.optimise(self.spec.cc_iterations)
            except MissionError as e:
                self.stop_reason = str(e)
                break
            stopped = self.placement.cc.stop_reason
            # The paper sends the robots to the representative set 𝔋. Beyond it: when the incumbent (the best
            # layout satisfying constraint (6), re-scored on this map) is better, they go there instead, so a
            # round of exploration by the species (removals, diversification) never moves the fleet backwards.
            sensors = [s for _, s in reps]
            species = {id(s): sp for sp, s in reps}
            evaluator = self.placement.map_problem().evaluator
            best = [PlacedSensor(s.sensor_type, s.params.copy()) for s in self.placement.cc.best_layout]
            if best and score_layout(evaluator, best) < score_layout(evaluator, sensors) - 1e-9:
                sensors, species = best, {}
            last = stopped or k == self.spec.max_rounds - 1  # CC's stop rule fired, or the rounds run out
            if last and self.placement.cc.best_layout:  # the last move: to the refined incumbent, as a known map's run
                sensors, species = self.placement.refined(evaluator), {}
            goals = self.placement.pick_goals(sensors, evaluator)
            self.motion.planner.no_path = set()
            moves = {name: s.params for name, s in goals.items()}
            moves.update(self._out_of_the_way(moves))
            unreachable = [n for n in self.motion.move(moves) if n in goals]  # map-blocked or held up
            lost_incumbent = False
            for name in unreachable:
                r = self._by_name[name]
                blocked = name in self.motion.planner.no_path  # by the map or a failed robot, for good
                self.events.append({"t": round(self.t, 2), "event": "unreachable" if blocked else "not-reached",
                                    "robot": name, "goal": [round(float(v), 3) for v in goals[name].params]})
                if not blocked:
                    continue  # robots held it up (no schedule, or it waited too long): the pose stays feasible
                self.placement.blocked.setdefault(r.kind, []).append(goals[name].params[:-1].copy())
                sp = species.get(id(goals[name]))
                if sp is not None and sp in self.placement.cc.population:
                    self.placement.cc.remove_species(sp)  # its pose is infeasible now; CC may add another species
                lost_incumbent |= not species  # it was the incumbent's pose: that layout cannot be had
            if lost_incumbent:
                self.placement.cc.incumbent.forget()
            self.layout = self._layout_after_move(goals, unreachable)
            self.placement.handle_failures()
            mp = self.placement.map_problem()
            npde_map, placed = self.achieved(mp.evaluator)
            self._classes, self._npde_map = map_classes(mp.evaluator, mp.region, [s for _, s in placed])
            npde_true, _ = self.achieved()
            self.history.append([self.placement.evaluations, npde_map])
            self.rounds.append({"round": k + 1, "sim_time_s": round(self.t, 2),
                                "wall_time_s": round(time.perf_counter() - self.t_wall0, 2),
                                "cc_iterations": self.placement.cc.iteration, "cc_best_npde": self.placement.cc.best_npde,
                                "npde_map": npde_map, "npde_true": npde_true,
                                "robots": sorted(self.layout), "not_reached": unreachable,
                                "map_occupied": len(self.map.occupied_keys())})
            self.log(f"  round {k + 1}: t={self.t:.0f} s, NPDE map {npde_map:.4f} / true {npde_true:.4f}, "
                     f"{len(self.layout)} robots, {time.perf_counter() - self.t_wall0:.0f} s wall")
            if stopped:
                self.stop_reason = stopped
                break
            # the fleet stands where it should: covered as CC counts it (the target less its Monte-Carlo margin)
            if o.target_npde is not None and npde_map <= self.placement.cc.tolerance and (
                    mp.validation is None or npde_on(mp.validation, [s for _, s in placed]) <= self.placement.cc.tolerance):
                self.stop_reason = "target"
                break
            if self._out_of_time():
                break
        else:
            self.stop_reason = self.stop_reason or "rounds"
        self.complete = True
        return self.record()

    def record(self) -> dict:
        """The result as it stands (complete or not). `npde` and the out-of-sample NPDE are on the true
        geometry (the problem's region and one drawn afresh, `out_of_sample_npde3d`), `npde_map` on the map."""
        npde_true, placed = self.achieved()
        out_of_sample = out_of_sample_npde3d(self.problem, [s for _, s in placed], seed=self.seed)
        try:
            npde_map = self.achieved(self.placement.map_problem().evaluator)[0]
        except MissionError:
            npde_map = 1.0
        quality = map_quality(self.map, self.problem.V, self.problem.F, box=None)
        return {
            "npde": npde_true, **out_of_sample.to_json(), "npde_map": npde_map,
            "npde_all_standing": self.achieved(everyone=True)[0],
            "map": self.map_label, "complete": self.complete,
            "stop_reason": self.stop_reason or "interrupted",
            "sensors": [s.to_json(name) for name, s in placed],
            "evaluations": self.placement.evaluations, "wall_time_s": time.perf_counter() - self.t_wall0,
            "sim_time_s": self.t, "history": self.history, "seed": self.seed, "rounds": self.rounds,
            "travel_m": {r.name: round(r.travelled, 3) for r in self.robots},
            **self.world.record(),
            "emergency_stops": self.motion.emergency_stops,
            "failed_robots": [r.name for r in self.robots if not r.alive],
            "map_stats": self.map.stats(), "map_quality": quality, "timings_s": self.timings.to_json(),
            "events": self.events,
            # CC's own structural events, [iteration, add | remove | trial | best, sensors, NPDE]
            "cc_events": [[int(i), what, int(n), float(f)] for i, what, n, f in self.placement.cc.events] if self.placement.cc else [],
            "scenario": self.scenario.name, "visibility": "embree (map)",
            "samples": sum(v.region.samples for v in self.scenario.viewers),
        }
