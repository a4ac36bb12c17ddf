"""3D scenarios (Sec. VI-B), known environment: scenario -> Drake twin -> region -> CC -> layout.

The run folder made of that layout is `outputs3d`'s; the fleet's limit on the problem is `bounds3d`'s.
The environment the optimiser sees is the true geometry exported from the SceneGraph (`--map known`);
visibility is one of two backends over that same geometry: Embree rays (default) or Drake's RenderDepthImage.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from .pipeline import (IN_SAMPLE, OUT_OF_SAMPLE, OUT_OF_SAMPLE_FACTOR, VALIDATION, OutOfSample, cc_config, combination_of,
                       npde_on, stop_criteria)
from .refinement import best_of_starts, refined
from .placement.camera import Camera, as_matrix
from .placement.cc import CooperativeCMA
from .placement.cost import NPDEEvaluator, Region, merged_regions
from .placement.glob import run_glob
from .placement.region3d import RegionError, region3d
from .placement.result import PlacedSensor, PlacementResult
from .placement.species import RobotCamera
from .placement.visibility import DepthImageVisibility, EmbreeVisibility, ray_scene
from .plant.bodies import ROBOT_RADIUS
from .plant.clearance import ClearanceChecker
from .free_space import resolve_auto, start_params, start_problems
from .plant.diagram import Twin, build_twin, render_cameras
from .plant.geometry import environment_triangles
from .scenario import Scenario3d, camera_from_spec, viewer_keys
from .typed_yaml import ConfigError, raise_problems

BACKENDS = ("embree", "render")


def look_at(p_WC, target_W, up_W=(0.0, 0.0, 1.0)) -> np.ndarray:
    """X_WC (4x4) of a Drake camera at p_WC whose +z points at target_W, image 'up' towards up_W."""
    z = np.asarray(target_W, float) - np.asarray(p_WC, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up_W)
    if np.linalg.norm(x) < 1e-9:  # looking straight up or down: any right vector will do
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = p_WC
    return X


def virtual_camera_pose(spec) -> np.ndarray:
    if spec.pose.look_at is not None:
        return look_at(spec.pose.xyz, spec.pose.look_at)
    from pydrake.math import RollPitchYaw
    return RigidTransform(RollPitchYaw(np.radians(spec.pose.rpy_deg)), spec.pose.xyz).GetAsMatrix4()


@dataclass(frozen=True)
class Viewer:
    """A virtual camera s_v: its camera, pose X_WV (4x4), region spec and weight (a ViewerSpec, built)."""

    name: str
    camera: Camera
    X_WV: np.ndarray
    region: object  # Region3dSpec
    weight: float


def viewers_of(scenario: Scenario3d) -> list[Viewer]:
    return [Viewer(v.name, camera_from_spec(v.camera), virtual_camera_pose(v), v.region, v.weight)
            for v in scenario.viewers]


@dataclass
class Problem3D:
    scenario: Scenario3d
    twin: Twin
    checker: ClearanceChecker
    V: np.ndarray
    F: np.ndarray
    viewers: list[Viewer]
    region: Region
    evaluator: NPDEEvaluator
    types: list[RobotCamera]
    backend: str
    scene: object  # the Embree scene of V, F (ray_scene)
    seed: int  # of the region's samples (IN_SAMPLE stream)

    @property
    def virtual_camera(self) -> Camera:
        """The first viewer's camera: what needs one (the explorer's goal, `auto` starts, the pages) takes it."""
        return self.viewers[0].camera

    @property
    def X_WV(self) -> np.ndarray:
        return self.viewers[0].X_WV


class DrakeDepthRenderer:
    """`render_depth(camera, X_WC)` for DepthImageVisibility: QueryObject.RenderDepthImage at the camera's own
    resolution, range from 1 cm (so near occluders count) to its far limit."""

    def __init__(self, twin: Twin, query_object):
        self.query = query_object
        self.world = twin.scene_graph.world_frame_id()
        self._cams = {}

    def __call__(self, camera: Camera, X_WC: np.ndarray):
        if camera not in self._cams:
            near_cam = dataclasses.replace(camera, range=(0.02, camera.range[1]))
            _, depth_cam = render_cameras(near_cam)
            self._cams[camera] = depth_cam
        depth_cam = self._cams[camera]
        X = RigidTransform(RotationMatrix(as_matrix(X_WC)[:3, :3]), as_matrix(X_WC)[:3, 3])
        img = self.query.RenderDepthImage(depth_cam, self.world, X)
        intr = depth_cam.core().intrinsics()
        return (np.asarray(img.data)[:, :, 0], intr.focal_x(), intr.focal_y(), intr.center_x(), intr.center_y())


def scene_geometry(scenario: Scenario3d, *, file=None, meshcat=None):
    """(twin, checker, V, F, scene): the diagram, the exact collision check, the environment's triangles and
    their Embree scene."""
    twin = build_twin(scenario, file=file or scenario.source_path, meshcat=meshcat)
    checker = ClearanceChecker(twin, {r.type: r.clearance for r in scenario.fleet})
    V, F = environment_triangles(checker.query, exclude_frames=checker.robot_frames)
    return twin, checker, V, F, ray_scene(V, F)


def build_problem3d(scenario: Scenario3d, *, seed: int, backend: str = "embree", file=None,
                    meshcat=None) -> Problem3D:
    """The twin, the true geometry's triangles, the region's samples (drawn once, from `seed`) and the types."""
    file = file or scenario.source_path
    twin, checker, V, F, scene = scene_geometry(scenario, file=file, meshcat=meshcat)
    viewers = viewers_of(scenario)
    raise_problems(resolve_auto(scenario, checker.free, V, viewers[0].X_WV, file=file))  # `auto` bounds and starts
    problems = start_problems(scenario, checker, scene, V, F, file=file)  # every bad start, with the way out
    try:
        region = region_samples3d(scenario, scene, V, F, viewers, seed=seed, stream=IN_SAMPLE, file=file)
    except ConfigError as e:
        raise_problems(problems + e.problems)  # the starts' and the regions' problems together
    raise_problems(problems)
    evaluator = evaluator3d(scenario, region, backend, twin, checker, V, F)
    lo, hi = V.min(axis=0), V.max(axis=0)
    types = []
    for i, spec in enumerate(scenario.fleet):
        if spec.count == 0:
            continue
        xy = spec.xy_bounds or [[lo[0], lo[1]], [hi[0], hi[1]]]
        robot = next(r for r in twin.robots if r.spec is spec)
        t = RobotCamera(name=spec.type if sum(s.type == spec.type for s in scenario.fleet) == 1
                        else f"{spec.type}{i}", kind=spec.type, camera=robot.camera,
                        X_BC=robot.X_BC.GetAsMatrix4(), xy_bounds=xy, z_bounds=spec.z_bounds,
                        max_count=spec.count, free=checker.free)
        t.spec = spec
        types.append(t)
    return Problem3D(scenario, twin, checker, V, F, viewers, region, evaluator, types, backend, scene, seed)


def region_samples3d(scenario: Scenario3d, scene, V, F, viewers: list[Viewer], *, seed: int, stream: int,
                     factor: int = 1, file=None) -> Region:
    """factor x `region.samples` samples of each viewer's 3D region (`region3d`), from the seed's `stream`
    (viewer k > 0: its own sub-stream), weighted as eq. (9) with several viewers wants (`merged_regions`)."""
    parts, problems = [], []
    for k, v in enumerate(viewers):
        rg = v.region
        try:
            parts.append(region3d(scene, V, F, v.camera, v.X_WV, m=factor * rg.samples,
                                  rng=np.random.default_rng([seed, stream] if k == 0 else [seed, stream, k]),
                                  density=rg.density, box=rg.box, all_surfaces=rg.all_surfaces))
        except RegionError as e:  # every viewer's problem, not the first
            cam_key, region_key = viewer_keys(scenario, k)
            problems.append(ConfigError(file or scenario.source_path,
                                        f"{region_key}.box" if rg.box is not None else cam_key, str(e)))
    raise_problems(problems)
    return merged_regions(parts, [v.weight for v in viewers])


def evaluator3d(scenario: Scenario3d, region: Region, backend: str, twin: Twin, checker: ClearanceChecker, V,
                F) -> NPDEEvaluator:
    """Eq. (9) on `region` with the scenario's f_c and the visibility `backend` built on its samples."""
    if backend == "embree":
        visibility = EmbreeVisibility(V, F, region.points_W, region.normals_W)
    elif backend == "render":
        visibility = DepthImageVisibility(DrakeDepthRenderer(twin, checker.query), region.points_W, region.normals_W)
    else:
        raise ValueError(f"unknown visibility backend {backend!r} (known: {', '.join(BACKENDS)})")
    return NPDEEvaluator(region, combination=combination_of(scenario), visibility=visibility)


def resampled_evaluator3d(problem: Problem3D, *, seed: int, stream: int, factor: int = 1) -> NPDEEvaluator:
    """Eq. (9) on the region drawn again (`factor` x as many samples, from the seed's `stream`), with the problem's
    visibility backend built on those samples and its f_c, on the problem's own geometry (nothing rebuilt)."""
    region = region_samples3d(problem.scenario, problem.scene, problem.V, problem.F, problem.viewers, seed=seed,
                              stream=stream, factor=factor)
    return evaluator3d(problem.scenario, region, problem.backend, problem.twin, problem.checker, problem.V, problem.F)


def out_of_sample_npde3d(problem: Problem3D, sensors: list[PlacedSensor], *, seed: int | None = None,
                         factor: int = OUT_OF_SAMPLE_FACTOR) -> OutOfSample:
    """What a user gets (3D): the layout's NPDE on `factor` x as many fresh samples, from the seed's
    OUT_OF_SAMPLE stream (default seed: the problem's)."""
    evaluator = resampled_evaluator3d(problem, seed=problem.seed if seed is None else seed, stream=OUT_OF_SAMPLE,
                                      factor=factor)
    return OutOfSample(npde_on(evaluator, sensors), evaluator.region.size)


def validation_evaluator3d(problem: Problem3D) -> NPDEEvaluator | None:
    """The VALIDATION draw (as many samples), on which CC checks that a layout meets the target; None without
    a target."""
    if problem.scenario.optimiser.target_npde is None:
        return None
    return resampled_evaluator3d(problem, seed=problem.seed, stream=VALIDATION)


class KeepApart:
    """Beyond the paper: two robots cannot share a place. `apart(type_a, q_a, type_b, q_b)` holds when their bodies
    are at least max(mission.robot_margin, either robot's clearance) + `extra` m apart, the distance the motion
    planner keeps between a moving robot and a standing one (the closed loop adds half a voxel of rounding).
    `push` is CC's repair for a candidate that is too close: it moves q_a straight away from q_b."""

    def __init__(self, scenario: Scenario3d, *, extra: float = 0.0):
        self.clearance: dict[str, float] = {}
        for spec in scenario.fleet:
            self.clearance[spec.type] = max(self.clearance.get(spec.type, 0.0), spec.clearance)
        self.margin = scenario.mission.robot_margin
        self.extra = extra

    def need(self, kind_a: str, kind_b: str) -> float:
        return max(self.margin, self.clearance[kind_a], self.clearance[kind_b]) + self.extra

    def __call__(self, type_a, q_a, type_b, q_b) -> bool:
        return self.kinds_apart(type_a.kind, q_a, type_b.kind, q_b)

    def mask(self, type_a, q_a, others) -> np.ndarray:
        """The rule against many (type, params) pairs at once (`placement.apart.apart_mask`): one vectorised
        distance per robot kind."""
        from .motion.deconflict import robot_distances
        ok = np.ones(len(others), bool)
        for kind in {t.kind for t, _ in others}:
            idx = [i for i, (t, _) in enumerate(others) if t.kind == kind]
            Q = np.array([np.asarray(others[i][1], float)[:3] for i in idx])
            ok[idx] = robot_distances(type_a.kind, np.asarray(q_a, float)[:3], kind, Q) >= self.need(type_a.kind, kind)
        return ok

    def kinds_apart(self, kind_a: str, q_a, kind_b: str, q_b) -> bool:
        """The rule for robot kinds ("ground" / "aerial") rather than sensor types."""
        from .motion.deconflict import robot_distance
        return robot_distance(kind_a, q_a, kind_b, q_b) >= self.need(kind_a, kind_b)

    def conflict_groups(self, poses) -> list[np.ndarray]:
        """Index groups of (type, params) poses of which at most one can hold a robot, for the no-overlap
        programme (`placement.bounds.ball_groups`): ground robots among themselves, aerial ones among themselves
        (a ground and an aerial robot meet only where a drone flies low; those pairs are left out)."""
        from .placement.bounds import ball_groups
        groups = []
        for kind, dims in (("ground", 2), ("aerial", 3)):
            idx = np.array([k for k, (t, _) in enumerate(poses) if t.kind == kind], int)
            if len(idx) > 1:
                distance = 2 * ROBOT_RADIUS[kind] + self.need(kind, kind)
                groups += [idx[g] for g in ball_groups(np.array([poses[k][1][:dims] for k in idx]), distance)]
        return groups

    def push(self, type_a, q_a, type_b, q_b) -> np.ndarray:
        """q_a moved away from q_b (horizontally, or in 3D for two aerial robots) until the bodies are `need`
        apart, 1 mm to spare; its other parameters (height of a ground robot, yaw) unchanged."""
        q = np.asarray(q_a, float).copy()
        dims = 3 if type_a.kind == type_b.kind == "aerial" else 2
        d = q[:dims] - np.asarray(q_b, float)[:dims]
        norm = float(np.linalg.norm(d))
        u = d / norm if norm > 1e-9 else np.eye(dims)[0]
        gap = ROBOT_RADIUS[type_a.kind] + ROBOT_RADIUS[type_b.kind] + self.need(type_a.kind, type_b.kind) + 1e-3
        q[:dims] = np.asarray(q_b, float)[:dims] + u * max(gap, norm)
        return q


def run_placement3d(problem: Problem3D, *, algorithm: str, seed: int, on_iteration=None) -> PlacementResult:
    s = problem.scenario
    if algorithm == "cc":
        apart, validation = KeepApart(s), validation_evaluator3d(problem)

        def start(seed_k: int, o) -> PlacementResult:  # Alg. 1 and the refinement step
            result = CooperativeCMA(problem.evaluator, problem.types, cc_config(s, o),
                                    seed=seed_k, on_iteration=on_iteration, apart=apart, validation=validation).run()
            return refined(problem.evaluator, result, o, apart=apart, fleet=problem.types, seed=seed_k)
        return best_of_starts(start, s.optimiser, problem.evaluator, seed=seed, validation=validation)
    if algorithm == "glob":  # the whole fleet at once, fixed n; collision-free and apart, as CC's robots
        fleet = [t for t in problem.types for _ in range(t.max_count)]
        return run_glob(problem.evaluator, fleet, seed=seed, sigma0=s.optimiser.sigma0, stop=stop_criteria(s),
                        apart=KeepApart(s), validation=validation_evaluator3d(problem))
    raise ValueError(f"3D supports cc and glob, not {algorithm!r}")


def robots_of(problem: "Problem3D", t: RobotCamera) -> list:
    return [r for r in problem.twin.robots if r.spec is t.spec]


def robot_start(problem: "Problem3D", robot) -> np.ndarray | None:
    j = [r for r in problem.twin.robots if r.spec is robot.spec].index(robot)
    return start_params(robot.spec, j) if robot.spec.starts else None
