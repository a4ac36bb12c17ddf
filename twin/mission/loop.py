"""The digital twin's closed loop in an initially unknown environment (Sec. VI-B, VII; `twin run --map unknown`).

The Drake simulation plays the real world: robots are posed kinematically along their trajectories, their
RgbdSensors render depth images of the true scene, and those images (with Kinect noise) are the only way the
fleet learns the environment. The loop is the paper's:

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

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..motion.deconflict import robot_distance
from ..perception.octomap_map import OccupancyMap
from ..perception.quality import map_quality
from ..pipeline import VALIDATION, cc_config, combination_of, npde_on, refined
from ..pipeline3d import KeepApart, Problem3D, out_of_sample_npde3d, robot_start
from ..placement.camera import pixel_density
from ..placement.cc import CooperativeCMA, StopCriteria
from ..placement.cost import NPDEEvaluator, Region, uniform_required_density
from ..placement.region3d import RegionError, in_box, sample_seen_surface, sample_surfaces_in_box
from ..placement.result import PlacedSensor, score_layout
from ..placement.species import RobotCamera
from ..placement.visibility import EmbreeVisibility, ray_scene
from .motion import FleetMotion
from .world import FleetRobot, Timings, World

import logging  # noqa: E402

# pydrake logs through Python's logging; SceneGraphCollisionChecker says "Allocating contexts" at every build
logging.getLogger("drake").setLevel(logging.WARNING)

BLOCKED_RADIUS = 0.3  # m: an unreachable goal makes poses of that type this close to it infeasible


class MissionError(RuntimeError):
    """The mission cannot go on (e.g. the virtual camera sees no mapped surface); the run still writes out."""


@dataclass
class MapProblem:
    """The optimiser's view of the world on one map revision."""

    region: Region
    evaluator: NPDEEvaluator
    revision: int
    validation: NPDEEvaluator | None = None  # the map's region drawn again: CC checks the target on it


def parse_failures(texts) -> list[tuple[str, float]]:
    """`ROBOT@T` (sim seconds) -> [(robot, T)]; ValueError with the offending text."""
    out = []
    for text in texts or []:
        name, sep, t = text.partition("@")
        try:
            if not sep or not name:
                raise ValueError
            out.append((name, float(t)))
        except ValueError:
            raise ValueError(f"--fail {text!r}: expected ROBOT@SECONDS, e.g. aerial_0@30") from None
    return out


def map_region(occ_map: OccupancyMap, problem: Problem3D, rng: np.random.Generator
               ) -> tuple[Region, tuple, np.ndarray]:
    """Eq. (9) on the map: rays through the virtual camera's pixels hit the map's surface (voxel faces); hits
    beside their voxel's end points are dropped, the others move onto the surface the end points show and
    take its normal (`OccupancyMap.surface_samples`); the required density as in the known-map case. Returns
    the region, the map's (V, F) and the face points the samples came from (where occlusion rays start)."""
    V, F = occ_map.surface_triangles()
    if not len(F):
        raise MissionError("the map holds no surface yet")
    rg = problem.scenario.region
    scene = ray_scene(V, F)
    box = rg.box
    if box is not None:  # the voxel faces lie up to a voxel off the true surface: draw from a grown box
        r = occ_map.resolution
        box = [v - r for v in box[:3]] + [v + r for v in box[3:]]
    faces, points, normals = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    for _ in range(4):  # top up what the true box and the support trim
        try:
            if rg.all_surfaces:
                f, n_face = sample_surfaces_in_box(V, F, box, rg.samples, rng)
            else:
                f, n_face = sample_seen_surface(scene, problem.virtual_camera, problem.X_WV, rg.samples, rng,
                                                box=box)
        except RegionError as e:
            raise MissionError(f"on the map, {e}") from None
        # A face point beside its voxel's end points is no surface: the voxel is one a surface only grazes (a
        # column's edge); on the true scene that pixel's ray passes the edge. The others lie on the surface the
        # end points show (inside their voxels); occlusion rays still start at the voxel faces, which are the
        # occluders' own geometry.
        p, n, keep = occ_map.surface_samples(f, n_face, problem.X_WV[:3, 3])
        f, p, n = f[keep], p[keep], n[keep]
        if rg.box is not None:  # on the estimated surface, the user's box holds again (to a quarter voxel)
            tol = 0.25 * occ_map.resolution
            keep = in_box(p, [v - tol for v in rg.box[:3]] + [v + tol for v in rg.box[3:]])
            f, p, n = f[keep], p[keep], n[keep]
        faces, points, normals = np.vstack([faces, f]), np.vstack([points, p]), np.vstack([normals, n])
        if len(points) >= rg.samples:
            break
    if not len(points):
        raise MissionError("on the map, no surface lies inside region.box")
    faces, points, normals = faces[:rg.samples], points[:rg.samples], normals[:rg.samples]
    if rg.density is not None:
        required = uniform_required_density(len(points), rg.density)
    else:
        required = pixel_density(problem.virtual_camera, problem.X_WV, points, normals)
    required = required * problem.scenario.mission.map_density_margin
    return Region(points, normals, required), (V, F), faces


def useful_poses(evaluator, sensors: list[PlacedSensor], contribution_factor: float
                 ) -> tuple[list[PlacedSensor], list[PlacedSensor]]:
    """The poses of a layout a robot should go to, and the others: a pose whose sensor's eq. (11) contribution
    to the whole layout on `evaluator` is below T_c = contribution_factor / n (eq. 6) or zero is not worth
    the travel. Sets every sensor's contribution."""
    score_layout(evaluator, sensors)
    t_c = contribution_factor / max(1, len(sensors))
    useful = [s for s in sensors if s.contribution >= t_c and s.contribution > 0]
    kept = {id(s) for s in useful}
    return useful, [s for s in sensors if id(s) not in kept]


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
        self.failures = sorted(failures, key=lambda f: f[1])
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
        names = {r.name for r in self.robots}
        for name, _ in self.failures:
            if name not in names:
                raise ValueError(f"--fail {name}: no such robot (fleet: {', '.join(sorted(names))})")
        self.t_wall0 = time.perf_counter()
        self.timings = Timings()
        self.events: list[dict] = []
        self.world = World(problem, self.robots, rng=self.rng, events=self.events, timings=self.timings)
        self.rounds: list[dict] = []
        self.history: list[list[float]] = []
        self.evaluations = 0
        self.blocked: dict[str, list[np.ndarray]] = {}  # kind -> unreachable goal positions
        self.incumbent: list[tuple[object, np.ndarray]] = []  # (spec, params) of the last representatives
        self.layout: dict[str, PlacedSensor] = {}  # robot -> the pose it holds in the layout
        self._mp: MapProblem | None = None
        self.cc: CooperativeCMA | None = None
        self.complete = False
        self.stop_reason = ""
        self.meshcat = meshcat
        self.live = live and meshcat is not None
        # goals far enough apart for one robot to be planned with the other standing there (the planning world
        # has standing robots' exact shapes; 1 cm to spare)
        self._apart_rule = KeepApart(self.scenario, extra=0.01)
        self.motion = FleetMotion(problem, self.world, self.map, rng=self.rng, events=self.events,
                                  timings=self.timings, apart_rule=self._apart_rule, on_capture=self._sense,
                                  on_step=self._inject_faults, homes=self._home,
                                  meshcat=meshcat if self.live else None)
        self.types = self._map_types()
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
        """Meshcat: the map's voxels (inside the region coloured as in Fig. 6, others grey), every working
        robot's frustum and the NPDE on the map."""
        from ..plant.view import COLOURS, GREY, draw_frusta, draw_map, show_npde
        centres = self.map.occupied_centers()
        rgb = np.tile(GREY, (len(centres), 1))
        if self._classes is not None and len(centres):
            res = self.map.resolution
            index = {tuple(k): i for i, k in enumerate(np.floor(centres / res).astype(int))}
            points, cls = self._classes
            for c in (2, 1, 0):  # a voxel with any unseen sample shows red
                for key in map(tuple, np.floor(points[cls == c] / res).astype(int)):
                    i = index.get(key)
                    if i is not None:
                        rgb[i] = np.array(COLOURS[c]) / 255.0
        draw_map(self.meshcat, centres, self.map.resolution, rgb)
        draw_frusta(self.meshcat, [(self._type_of(r).camera, self._type_of(r).X_WC(r.q))
                                   for r in self.robots if r.alive])
        show_npde(self.meshcat, self._npde_map)
    def _out_of_the_way(self, goals: dict) -> dict:
        """Robots the layout does not use stay where they are, unless they stand where a layout robot must go:
        those go back to where they started (free, and apart from the other starts)."""
        out = {}
        for p in self.robots:
            if not p.alive or p.name in goals:
                continue
            for name, g in goals.items():
                if not self._apart_rule.kinds_apart(self._by_name[name].kind, g, p.kind, p.q):
                    out[p.name] = self._home[p.name]
                    self.events.append({"t": round(self.t, 2), "event": "out-of-the-way", "robot": p.name,
                                        "for": name})
                    break
        return out

    def _layout_after_move(self, goals: dict, unreachable: list) -> dict:
        """The robots that hold a layout pose after a move: those that reached their goals, and those of the
        previous layout that could not leave it (they still stand there and see)."""
        by_name = self._by_name
        layout = {}
        for name, s in goals.items():
            r = by_name[name]
            if not r.alive:
                continue
            if name not in unreachable:
                layout[name] = s
            elif name in self.layout and np.allclose(r.q, self.layout[name].params, atol=1e-6):
                layout[name] = self.layout[name]
        return layout

    def _inject_faults(self, trajs: dict) -> None:
        while self.failures and self.failures[0][1] <= self.t:
            name, t_fail = self.failures.pop(0)
            r = self._by_name[name]
            if r.alive:
                r.alive = False
                trajs.pop(name, None)  # it stops where it is and its sensor goes dark
                self.layout.pop(name, None)
                self.events.append({"t": round(self.t, 2), "event": "failure", "robot": name})
                self.log(f"  t={self.t:.1f} s: {name} failed; the others re-optimise")

    def _handle_failures(self) -> None:
        """A failed robot's type has one robot fewer: CC keeps at most that many species of it."""
        for t in self.types:
            alive = sum(1 for r in self.robots if r.spec is t.spec and r.alive)
            if alive < t.max_count:
                t.max_count = alive
                if self.cc is not None:
                    self.cc.remove_species_of(t, alive)
                    self.cc.forget_incumbent_beyond(t, alive)

    def _turn(self, turns: dict) -> None:
        self.world.turn(turns, math.radians(self.spec.yaw_rate_deg))
        self._inject_faults({})

    # --- the optimiser's side ------------------------------------------------------------------------------
    def _free_on_map(self, kind: str, params) -> bool:
        q = np.asarray(params, float)
        for p in self.blocked.get(kind, []):
            if np.linalg.norm(q[:len(p)] - p) < BLOCKED_RADIUS:
                return False
        for r in self.robots:  # a failed robot is an obstacle where it stopped (as the planner sees it)
            if not r.alive and robot_distance(kind, q, r.kind, r.q) < self.motion.keep_off(kind):
                return False
        return self.motion.planning_world().free(kind, q)

    def map_problem(self) -> MapProblem:
        """The region and evaluator of the current map (samples re-drawn per map revision, seeded)."""
        if self._mp is not None and self._mp.revision == self.map.revision:
            return self._mp
        t0 = time.perf_counter()
        evaluators = []
        for stream in ((), (VALIDATION,)) if self.scenario.optimiser.target_npde is not None else ((),):
            rng = np.random.default_rng([self.seed, 5, self.map.revision, *stream])
            region, (V, F), faces = map_region(self.map, self.problem, rng)
            visibility = EmbreeVisibility(V, F, faces, region.normals_W, offset=0.75 * self.map.resolution)
            evaluators.append(NPDEEvaluator(region, combination=combination_of(self.scenario), visibility=visibility))
        self.timings.map += time.perf_counter() - t0
        self._mp = MapProblem(evaluators[0].region, evaluators[0], self.map.revision, (evaluators + [None])[1])
        return self._mp

    def _map_types(self) -> list[RobotCamera]:
        """The robot types as the optimiser sees them on the map: poses checked against the map's occupied
        voxels (unknown space counts as free), unreachable goals and failed robots."""
        types = []
        for t in self.problem.types:
            mt = RobotCamera(name=t.name, kind=t.kind, camera=t.camera, X_BC=t.X_BC,
                             xy_bounds=[t.lower[:2], t.upper[:2]],
                             z_bounds=None if t.kind == "ground" else [t.lower[2], t.upper[2]],
                             max_count=t.max_count, free=self._free_on_map)
            mt.spec = t.spec
            types.append(mt)
        return types

    def optimise(self, iterations: int) -> list[tuple[object, PlacedSensor]]:
        """Alg. 1 goes on for `iterations` iterations on the current map: one CC for the whole mission, its
        species (and their CMA-ES states) carried over from round to round; when the map changed, the
        representatives are scored again on it. Returns the representative set 𝔋 (line 14) as
        (species, PlacedSensor); `self.cc.stop_reason` tells whether a stop rule fired."""
        mp = self.map_problem()
        t0 = time.perf_counter()
        if self.cc is None:
            o = self.scenario.optimiser
            cfg = dataclasses.replace(cc_config(self.scenario), stop=StopCriteria(
                patience=o.patience, target_npde=o.target_npde, max_evaluations=o.max_evaluations))
            self.cc = CooperativeCMA(mp.evaluator, self.types, cfg, apart=self._apart_rule,
                                     seed=int(np.random.default_rng([self.seed, 6]).integers(2 ** 31)),
                                     validation=mp.validation)
            self.cc.begin()
            self._cc_revision = mp.revision
        elif self._cc_revision != mp.revision:
            self.cc.change_evaluator(mp.evaluator, mp.validation)
            self._cc_revision = mp.revision
        for _ in range(iterations):
            if self.cc.step():
                break
        self.evaluations = self.cc.evaluations
        self.timings.optimise += time.perf_counter() - t0
        return [(sp, PlacedSensor(sp.type, sp.representative.copy())) for sp in self.cc.population]

    def refined(self, evaluator) -> list[PlacedSensor]:
        """CC's incumbent after the refinement step (`pipeline.refined`: the swap and the joint polish, on the
        map), so that the closed loop and a known map run one pipeline."""
        o = self.scenario.optimiser
        result = self.cc.result()
        out = refined(evaluator, result, o, apart=self._apart_rule, fleet=self.types, seed=self.seed)
        self.evaluations = self.cc.evaluations + out.evaluations - result.evaluations
        if out is not result:
            self.events.append({"t": round(self.t, 2), "event": "refined", "npde_map_before": result.npde,
                                "npde_map_after": out.npde, "robots": len(out.sensors)})
        return [PlacedSensor(s.sensor_type, s.params.copy()) for s in out.sensors]

    def pick_goals(self, sensors: list[PlacedSensor], evaluator) -> dict[str, PlacedSensor]:
        """Robot -> the layout pose it drives or flies to: only the poses worth going to (`useful_poses` on
        `evaluator`, the map's: a pose contributing less than T_c, or nothing, is dropped from the goals and
        recorded as a `not-driven` event), assigned by `assign`."""
        useful, idle = useful_poses(evaluator, sensors, self.scenario.optimiser.contribution_factor)
        for s in idle:
            self.events.append({"t": round(self.t, 2), "event": "not-driven", "type": s.sensor_type.name,
                                "goal": [round(float(v), 3) for v in s.params],
                                "contribution": round(float(s.contribution), 6)})
        return self.assign(useful)

    def assign(self, sensors: list[PlacedSensor]) -> dict[str, PlacedSensor]:
        """Within each type, the working robots take the poses of least total travel from where they are."""
        out = {}
        for spec in {id(s.sensor_type.spec): s.sensor_type.spec for s in sensors}.values():
            poses = [s for s in sensors if s.sensor_type.spec is spec]
            robots = [r for r in self.robots if r.spec is spec and r.alive]
            if not robots or not poses:
                continue
            cost = np.array([[np.linalg.norm(r.q[:-1] - p.params[:-1]) for p in poses] for r in robots])
            rows, cols = linear_sum_assignment(cost)
            out.update({robots[i].name: poses[j] for i, j in zip(rows, cols)})
        return out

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

    def _remember_classes(self, mp: MapProblem, placed) -> None:
        from ..figures import coverage_classes
        densities = [mp.evaluator.density(s.as_sensor()) for _, s in placed]
        combined = mp.evaluator.combined(densities) if densities else np.zeros(mp.region.size)
        self._classes = (mp.region.points_W, coverage_classes(mp.region.required, combined))
        self._npde_map = mp.evaluator.npde_of_densities(densities) if densities else 1.0

    # --- the loop ------------------------------------------------------------------------------------------
    def explore(self) -> None:
        """Alg. step 0 of Sec. VI-B: all robots look around where they start, then one goes to s_v's position."""
        yaw_step = math.pi / 4
        for _ in range(8):
            self._turn({r.name: yaw_step for r in self.robots if r.alive})
            self.capture()
            self._publish()
        p_WV = self.problem.X_WV[:3, 3]
        z_V = self.problem.X_WV[:3, 2]
        yaw = math.atan2(z_V[1], z_V[0]) % (2 * math.pi)
        alive = [r for r in self.robots if r.alive]
        if not alive:
            return
        explorer = min(alive, key=lambda r: (r.kind != "aerial", np.linalg.norm(r.q[:2] - p_WV[:2])))
        t = self._type_of(explorer)
        # At s_v first (or as near as the robot fits, behind it along its axis). A virtual camera may stand
        # farther from its subject than a Kinect reaches (the car door: 9 m against 5 m): while the map shows
        # nothing in its view, the explorer walks on along the virtual camera's axis, 2.5 m at a time.
        for k, ahead in enumerate([0.0, 2.5, 5.0, 7.5, 10.0]):
            if k and self._region_mapped():
                break
            goal = self._explore_goal(t, p_WV, z_V, yaw, ahead)
            self.events.append({"t": round(self.t, 2), "event": "explore", "robot": explorer.name,
                                "goal": None if goal is None else [round(float(v), 3) for v in goal]})
            if goal is not None:
                where = "the virtual camera's position" if ahead == 0 else f"{ahead:.1f} m along its axis"
                self.log(f"  t={self.t:.1f} s: {explorer.name} goes to {where}")
                if self.motion.move({explorer.name: goal}):
                    self.log(f"  {explorer.name} could not reach it; mapping from where it stopped")
            for pan in (-0.4, 0.8, -0.4):  # a glance to each side and back
                self._turn({explorer.name: pan} if explorer.alive else {})
                self.capture([explorer])
            if not explorer.alive or self._out_of_time():
                break

    def _region_mapped(self) -> bool:
        try:
            self.map_problem()
            return True
        except MissionError:
            return False

    def _explore_goal(self, t: RobotCamera, p_WV, z_V, yaw: float, ahead: float):
        """A free pose on the virtual camera's axis `ahead` m in front of it, or the nearest free one behind
        that point along the axis (within 3 m), or None."""
        axis = z_V[:2] / max(np.linalg.norm(z_V[:2]), 1e-9)
        for back in np.arange(0.0, 3.0, 0.25):
            xy = p_WV[:2] + (ahead - back) * axis
            z = p_WV[2] + (ahead - back) * z_V[2] / max(np.linalg.norm(z_V[:2]), 1e-9)
            params = np.array([xy[0], xy[1], yaw]) if t.kind == "ground" else np.array([xy[0], xy[1], z, yaw])
            params = np.clip(params, t.lower, t.upper)
            if self.motion.planning_world().free(t.kind, params):
                return params
        return None

    def run(self) -> dict:
        o = self.scenario.optimiser
        self.log(f"mission: {len(self.robots)} robots, map {self.map_label}, seed {self.seed}")
        self.explore()
        self._handle_failures()
        if self._out_of_time() or not any(r.alive for r in self.robots):
            self.stop_reason = self.stop_reason or "no robot left"
            self.complete = True
            return self.record()
        for k in range(self.spec.max_rounds):
            try:
                reps = self.optimise(self.spec.cc_iterations)
            except MissionError as e:
                self.stop_reason = str(e)
                break
            stopped = self.cc.stop_reason
            # The paper sends the robots to the representative set 𝔋. Beyond it: when the incumbent (the best
            # layout satisfying constraint (6), re-scored on this map) is better, they go there instead, so a
            # round of exploration by the species (removals, diversification) never moves the fleet backwards.
            sensors = [s for _, s in reps]
            species = {id(s): sp for sp, s in reps}
            evaluator = self.map_problem().evaluator
            best = [PlacedSensor(s.sensor_type, s.params.copy()) for s in self.cc.best_layout]
            if best and score_layout(evaluator, best) < score_layout(evaluator, sensors) - 1e-9:
                sensors, species = best, {}
            last = stopped or k == self.spec.max_rounds - 1  # CC's stop rule fired, or the rounds run out
            if last and self.cc.best_layout:  # the last move: to the refined incumbent, as a known map's run
                sensors, species = self.refined(evaluator), {}
            goals = self.pick_goals(sensors, evaluator)
            self.motion.no_path = set()
            moves = {name: s.params for name, s in goals.items()}
            moves.update(self._out_of_the_way(moves))
            unreachable = [n for n in self.motion.move(moves) if n in goals]
            lost_incumbent = False
            for name in unreachable:
                r = self._by_name[name]
                self.events.append({"t": round(self.t, 2), "event": "unreachable", "robot": name,
                                    "goal": [round(float(v), 3) for v in goals[name].params]})
                if name not in self.motion.no_path:
                    continue  # it could not be scheduled or waited too long: the pose itself may be fine
                self.blocked.setdefault(r.kind, []).append(goals[name].params[:-1].copy())
                sp = species.get(id(goals[name]))
                if sp is not None and sp in self.cc.population:
                    self.cc.remove_species(sp)  # its pose is infeasible now; CC may add another species
                lost_incumbent |= not species  # it was the incumbent's pose: that layout cannot be had
            if lost_incumbent:
                self.cc.forget_incumbent()
            self.layout = self._layout_after_move(goals, unreachable)
            self._handle_failures()
            mp = self.map_problem()
            npde_map, placed = self.achieved(mp.evaluator)
            self._remember_classes(mp, placed)
            npde_true, _ = self.achieved()
            self.history.append([self.evaluations, npde_map])
            self.rounds.append({"round": k + 1, "sim_time_s": round(self.t, 2),
                                "wall_time_s": round(time.perf_counter() - self.t_wall0, 2),
                                "cc_iterations": self.cc.iteration, "cc_best_npde": self.cc.best_npde,
                                "npde_map": npde_map, "npde_true": npde_true,
                                "robots": sorted(self.layout), "unreachable": unreachable,
                                "map_occupied": self.map.stats()["occupied_voxels"]})
            self.log(f"  round {k + 1}: t={self.t:.0f} s, NPDE map {npde_map:.4f} / true {npde_true:.4f}, "
                     f"{len(self.layout)} robots, {time.perf_counter() - self.t_wall0:.0f} s wall")
            if stopped:
                self.stop_reason = stopped
                break
            # the fleet stands where it should: covered as CC counts it (the target less its Monte-Carlo margin)
            if o.target_npde is not None and npde_map <= self.cc.tolerance and (
                    mp.validation is None or npde_on(mp.validation, [s for _, s in placed]) <= self.cc.tolerance):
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
            npde_map = self.achieved(self.map_problem().evaluator)[0]
        except MissionError:
            npde_map = 1.0
        quality = map_quality(self.map, self.problem.V, self.problem.F, box=None)
        return {
            "npde": npde_true, **out_of_sample.to_json(), "npde_map": npde_map,
            "npde_all_standing": self.achieved(everyone=True)[0],
            "map": self.map_label, "complete": self.complete,
            "stop_reason": self.stop_reason or "interrupted",
            "sensors": [s.to_json(name) for name, s in placed],
            "evaluations": self.evaluations, "wall_time_s": time.perf_counter() - self.t_wall0,
            "sim_time_s": self.t, "history": self.history, "seed": self.seed, "rounds": self.rounds,
            "travel_m": {r.name: round(r.travelled, 3) for r in self.robots},
            **self.world.record(),
            "emergency_stops": self.motion.emergency_stops,
            "failed_robots": [r.name for r in self.robots if not r.alive],
            "map_stats": self.map.stats(), "map_quality": quality, "timings_s": self.timings.to_json(),
            "events": self.events,
            # CC's own structural events, [iteration, add | remove | trial | best, sensors, NPDE]
            "cc_events": [[int(i), what, int(n), float(f)] for i, what, n, f in self.cc.events] if self.cc else [],
            "scenario": self.scenario.name, "visibility": "embree (map)",
            "samples": self.scenario.region.samples,
        }

    def finish_recording(self) -> str | None:
        """Meshcat's static page of the whole mission (replay.html), when there is a Meshcat."""
        if self.visualizer is None:
            return None
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()
        return self.meshcat.StaticHtml()


def write_mission_outputs(mission: Mission, out) -> dict:
    """result.json, map.bt, coverage.png and views/ (on the true geometry, the robots where they stand),
    scene.html (the final state) and replay.html (the whole mission), keeping whatever is already written."""
    from pathlib import Path

    from ..pipeline import write_json
    from ..pipeline3d import write_pictures
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rec = mission.record()
    mission.map.write(out / "map.bt")
    write_json(out / "result.json", rec)
    _, placed = mission.achieved()
    assigned = dict(placed)
    view = None
    if mission.meshcat is not None:
        from ..plant.view import TwinView
        view = TwinView(mission.problem, mission.meshcat)
    if mission.meshcat is not None:
        mission.draw_map_view()  # the final map, coloured, in scene.html and replay.html
    write_pictures(mission.problem, [s for _, s in placed], assigned, rec["npde"], out, view=view,
                   robots_in_coverage=True, poses={r.name: r.q for r in mission.robots})
    html = mission.finish_recording()
    if html:
        (out / "replay.html").write_text(html)
    return rec
