"""One placement round of the closed loop: CC (Alg. 1) on the current map, the refinement, the goals.

`PlacementRound` keeps Alg. 1's state from round to round (one `CooperativeCMA` for the whole mission, its
species carried over). Each round it draws the region on the map's surface (`map_region`, eq. 9 on the map),
runs CC for a number of iterations, and turns a layout into goals: the poses worth driving to (`useful_poses`,
eq. 6 and 11) assigned to the working robots by least travel. Poses are checked on the map (unknown space is
free), off unreachable goals (`blocked`) and failed robots. It reads the map and the world; it moves nobody.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..motion.deconflict import robot_distance
from ..perception.octomap_map import OccupancyMap
from ..pipeline import VALIDATION, cc_config, combination_of
from ..refinement import best_of_starts, refined
from ..pipeline3d import Problem3D
from ..placement.camera import pixel_density
from ..placement.cc import CooperativeCMA
from ..placement.stop import StopCriteria
from ..placement.cost import (NPDEEvaluator, Region, contribution_threshold, merged_regions,
                              uniform_required_density)
from ..placement.region3d import RegionError, in_box, sample_seen_surface, sample_surfaces_in_box
from ..placement.result import PlacedSensor, PlacementResult, score_layout
from ..placement.species import RobotCamera
from ..placement.visibility import EmbreeVisibility, ray_scene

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


def map_region(occ_map: OccupancyMap, problem: Problem3D, rng: np.random.Generator, viewers=None, scene=None
               ) -> tuple[Region, tuple, np.ndarray]:
    """Eq. (9) on the map, for each of `viewers` (default: the problem's), merged as on the known map
    (`merged_regions`). Returns the region, the map's (V, F) and the face points the samples came from (where
    occlusion rays start). `scene`: the Embree scene of the map's (V, F), if the caller has it."""
    V, F = occ_map.surface_triangles()
    if not len(F):
        raise MissionError("the map holds no surface yet")
    scene = ray_scene(V, F) if scene is None else scene
    parts = [viewer_map_samples(occ_map, problem, scene, V, F, v, rng) for v in viewers or problem.viewers]
    region = merged_regions([r for r, _ in parts], [v.weight for v in viewers or problem.viewers])
    return region, (V, F), np.vstack([f for _, f in parts])


def viewer_map_samples(occ_map: OccupancyMap, problem: Problem3D, scene, V, F, viewer, rng
                       ) -> tuple[Region, np.ndarray]:
    """One viewer's region on the map and its face points: rays through the virtual camera's pixels hit the
    map's surface (voxel faces); hits beside their voxel's end points are dropped, the others move onto the
    surface the end points show and take its normal (`OccupancyMap.surface_samples`); the required density as
    in the known-map case, times the mission's map_density_margin."""
    rg = viewer.region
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
                f, n_face = sample_seen_surface(scene, viewer.camera, viewer.X_WV, rg.samples, rng, box=box)
        except RegionError as e:
            raise MissionError(f"on the map, {e}") from None
        # A face point beside its voxel's end points is no surface: the voxel is one a surface only grazes (a
        # column's edge); on the true scene that pixel's ray passes the edge. The others lie on the surface the
        # end points show (inside their voxels); occlusion rays still start at the voxel faces, which are the
        # occluders' own geometry.
        p, n, keep = occ_map.surface_samples(f, n_face, viewer.X_WV[:3, 3])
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
        required = pixel_density(viewer.camera, viewer.X_WV, points, normals)
    required = required * problem.scenario.mission.map_density_margin
    return Region(points, normals, required), faces


def useful_poses(evaluator, sensors: list[PlacedSensor], contribution_factor: float
                 ) -> tuple[list[PlacedSensor], list[PlacedSensor]]:
    """The poses of a layout a robot should go to, and the others: a pose whose sensor's eq. (11) contribution
    to the whole layout on `evaluator` is below T_c = contribution_factor / n (eq. 6) or zero is not worth
    the travel. Sets every sensor's contribution."""
    score_layout(evaluator, sensors)
    t_c = contribution_threshold(contribution_factor, len(sensors))
    useful = [s for s in sensors if s.contribution >= t_c and s.contribution > 0]
    kept = {id(s) for s in useful}
    return useful, [s for s in sensors if id(s) not in kept]


class PlacementRound:
    """Alg. 1 on the map for the robots of `world`, the planning world of `motion` checking poses; `events`
    and `timings` are the loop's."""

    def __init__(self, problem: Problem3D, occ_map: OccupancyMap, world, motion, *, seed: int, apart_rule,
                 events: list, timings):
        self.problem, self.map, self.world, self.motion, self.seed = problem, occ_map, world, motion, seed
        self.robots = world.robots
        self._apart_rule, self.events, self.timings = apart_rule, events, timings
        self.blocked: dict[str, list[np.ndarray]] = {}  # kind -> unreachable goal positions
        self.cc: CooperativeCMA | None = None
        self.evaluations = 0
        self._mp: MapProblem | None = None
        self._cc_revision = -1
        self.types = self._map_types()

    def handle_failures(self) -> None:
        """A failed robot's type has one robot fewer: CC keeps at most that many species of it."""
        for t in self.types:
            alive = sum(1 for r in self.robots if r.spec is t.spec and r.alive)
            if alive < t.max_count:
                t.max_count = alive
                if self.cc is not None:
                    self.cc.remove_species_of(t, alive)
                    self.cc.incumbent.forget_beyond(t, alive)

    def free_on_map(self, kind: str, params) -> bool:
        q = np.asarray(params, float)
        for p in self.blocked.get(kind, []):
            if np.linalg.norm(q[:len(p)] - p) < BLOCKED_RADIUS:
                return False
        for r in self.robots:  # a failed robot is an obstacle where it stopped (as the planner sees it)
            if not r.alive and robot_distance(kind, q, r.kind, r.q) < self.motion.planner.keep_off(kind):
                return False
        return self.motion.planner.planning_world().free(kind, q)

    def map_problem(self) -> MapProblem:
        """The region and evaluator of the current map (samples re-drawn per map revision, seeded)."""
        if self._mp is not None and self._mp.revision == self.map.revision:
            return self._mp
        t0 = time.perf_counter()
        evaluators = []
        scene = ray_scene(*self.map.surface_triangles())  # one per revision: both draws' rays and occlusions
        for stream in ((), (VALIDATION,)) if self.problem.scenario.optimiser.target_npde is not None else ((),):
            rng = np.random.default_rng([self.seed, 5, self.map.revision, *stream])
            region, (V, F), faces = map_region(self.map, self.problem, rng, scene=scene)
            visibility = EmbreeVisibility(V, F, faces, region.normals_W, offset=0.75 * self.map.resolution,
                                          scene=scene)
            evaluators.append(NPDEEvaluator(region, combination=combination_of(self.problem.scenario), visibility=visibility))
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
                             max_count=t.max_count, free=self.free_on_map)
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
            o = self.problem.scenario.optimiser
            cfg = dataclasses.replace(cc_config(self.problem.scenario), stop=StopCriteria(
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
        """CC's incumbent after the refinement step (`refinement.refined`: the swap and the joint polish, on the
        map), and its restarts (`refinement.best_of_starts`), so that the closed loop and a known map run one
        pipeline."""
        mp, result = self.map_problem(), self.cc.result()

        def start(seed: int, o) -> PlacementResult:  # the mission's Alg. 1, or a fresh one on the map, refined
            r = result if seed == self.seed else CooperativeCMA(
                evaluator, self.types, cc_config(self.problem.scenario, o), apart=self._apart_rule, seed=seed,
                validation=mp.validation).run()
            return refined(evaluator, r, o, apart=self._apart_rule, fleet=self.types, seed=seed)
        out = best_of_starts(start, self.problem.scenario.optimiser, evaluator, seed=self.seed,
                             validation=mp.validation)
        self.evaluations = self.cc.evaluations + out.evaluations - result.evaluations
        if out is not result:
            self.events.append({"t": round(self.world.t, 2), "event": "refined", "npde_map_before": result.npde,
                                "npde_map_after": out.npde, "robots": len(out.sensors)})
        return [PlacedSensor(s.sensor_type, s.params.copy()) for s in out.sensors]

    def pick_goals(self, sensors: list[PlacedSensor], evaluator) -> dict[str, PlacedSensor]:
        """Robot -> the layout pose it drives or flies to: only the poses worth going to (`useful_poses` on
        `evaluator`, the map's: a pose contributing less than T_c, or nothing, is dropped from the goals and
        recorded as a `not-driven` event), assigned by `assign`."""
        useful, idle = useful_poses(evaluator, sensors, self.problem.scenario.optimiser.contribution_factor)
        for s in idle:
            self.events.append({"t": round(self.world.t, 2), "event": "not-driven", "type": s.sensor_type.name,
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

