"""Scenario files: typed data (dataclasses) loaded from YAML, validated once, turned into a placement problem.

Every field has a default and a comment giving its meaning and unit. `load_scenario` raises `ConfigError`
("FILE: key.path: problem") for anything wrong, which the CLI prints as one line with exit status 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from .typed_yaml import Checks, ConfigError, infinite_values, load_typed, merge, parse_yaml, read_yaml

ALGORITHMS = ("cc", "glob", "dgc", "greedy")


@dataclass
class CameraSpec:
    """A pinhole camera (Sec. III); focal length and pixel size in one unit (m and m, or px and px)."""

    focal: float = 0.010  # focal length f
    pixel_size: list[float] = field(default_factory=lambda: [10e-6, 10e-6])  # (u, v)
    # (Θ, Φ), full angles, degrees; or Θ alone (horizontal), Φ then following from `resolution`'s aspect
    fov_deg: list[float] | float = field(default_factory=lambda: [40.0, 70.0])
    range: list[float] = field(default_factory=lambda: [0.0, math.inf])  # (near, far) depth, m
    resolution: list[int] | None = None  # rendered image (width, height) in px; None: from f and fov_deg


def vertical_fov_deg(horizontal_deg: float, resolution, pixel_size=(1.0, 1.0)) -> float:
    """Φ = 2 atan(tan(Θ / 2) · (H v) / (W u)) for an image of W x H pixels of size (u, v): the same focal
    length across and down."""
    (w, h), (u, v) = resolution, pixel_size
    return math.degrees(2 * math.atan(math.tan(math.radians(horizontal_deg) / 2) * (h * v) / (w * u)))


def camera_from_spec(spec: CameraSpec):
    """The placement model's Camera for a scenario's CameraSpec."""
    from .placement.camera import Camera
    return Camera(spec.focal, tuple(spec.pixel_size), tuple(spec.fov_deg), tuple(spec.range),
                  tuple(spec.resolution) if spec.resolution else None)


@dataclass
class Polygon2dRegion:
    """Sec. VI-A: a closed polygon on the floor z = 0, to be seen at a uniform density."""

    vertices: list[list[float]] = field(default_factory=list)  # [[x, y], ...] in m, not repeated at the end
    density: float = 0.3e6  # required pixel density d, px/m²
    samples: int = 2000  # Monte-Carlo samples m of eq. (9), uniform over the area


@dataclass
class DownwardCameras:
    """Cameras hovering over the floor looking straight down, s = [x, y, z, θ] (Sec. VI-A)."""

    camera: CameraSpec = field(default_factory=CameraSpec)
    z_bounds: list[float] = field(default_factory=lambda: [0.1, 3.0])  # altitude search range, m
    z_init: list[float] = field(default_factory=lambda: [0.3, 0.4])  # altitude of a new sensor, m
    xy_margin: float = 0.0  # how far outside the polygon's bounding box a camera may hover, m
    max_count: int = 64  # how many sensors exist


@dataclass
class OptimiserSpec:
    """Which algorithm places the sensors and its parameters (defaults: `CCConfig`'s)."""

    algorithm: str = "cc"  # cc | glob | dgc | greedy
    n: int = 1  # cc: species at the start; glob, dgc: the fixed number of sensors
    fixed_n: bool = False  # cc: keep n fixed (Alg. 1 lines 15-21 off)
    sigma0: list[float] = field(default_factory=lambda: [1.0, 45.0])  # initial CMA-ES step, [m, degrees]
    gamma: list[float] = field(default_factory=lambda: [0.05, 2.0])  # anti-contraction floor (Alg. 1 lines
    #                                                                 12-13), [m, degrees]
    floor: str = "std"  # what γ bounds: "std" (σ√C_ii) or "variance" (σ²C_ii, as printed)
    offspring: int = 8  # λ of each species' (1+λ)-CMA-ES
    stagnation_improvement: float = 0.025  # T_i, relative
    stagnation_window: float = 5.0  # I = window x n iterations
    contribution_factor: float = 0.25  # T_c = factor / n
    species_init: str = "random"  # new species: "random" (paper) or "aimed" at the worst-covered samples
    rest: bool = True  # beyond the paper: converged species wait until a change touches what they see (cc.CCConfig)
    # beyond the paper: after Alg. 1, its incumbent refined (`pipeline.refined`: on a 3D fleet the swap, then the
    # joint polish), within as many densities again as Alg. 1 spent; skipped when CC stopped at the target
    refine: bool = True
    patience: int = 50  # stop when the best has not improved over this many iterations
    max_evaluations: int | None = None  # stop after this many candidate evaluations
    target_npde: float | None = None  # the NPDE asked for: layouts below it count as covered (fewer sensors win
    #                                   among them) and CC stops there (with a margin, cc.CooperativeCMA.target_met)
    combination: str = "max"  # f_c: "max" (eq. 8) or "pnorm" ([9])
    p: float = 2.0  # exponent of the p-norm combination


@dataclass
class Scenario:
    """A placement scenario. `region` and `sensors` describe the 2D problem of Sec. VI-A."""

    name: str = "scenario"  # short identifier used in file names
    description: str = ""  # what it reproduces
    seed: int = 0  # default seed of `twin run`
    region: Polygon2dRegion = field(default_factory=Polygon2dRegion)
    sensors: DownwardCameras = field(default_factory=DownwardCameras)
    optimiser: OptimiserSpec = field(default_factory=OptimiserSpec)


def the_viewers(s: Scenario3d) -> None:
    """Fill `viewers` (one viewer: virtual_camera and region) and point virtual_camera and region at the first,
    so that whatever needs one camera (the explorer's goal, `auto` starts, the pages) takes the first viewer's."""
    if not s.viewers:
        s.viewers = [ViewerSpec("viewer", s.virtual_camera.camera, s.virtual_camera.pose, s.region, 1.0)]
    for k, v in enumerate(s.viewers):
        v.name = v.name or f"viewer{k}"
    s.virtual_camera = VirtualCameraSpec(s.viewers[0].camera, s.viewers[0].pose)
    s.region = s.viewers[0].region


def viewer_keys(s: Scenario3d, k: int) -> tuple[str, str]:
    """The file's keys of viewer k's camera and region: virtual_camera and region for a single viewer."""
    return (f"viewers[{k}]", f"viewers[{k}].region") if s.viewers_given else ("virtual_camera", "region")


def load_scenario(path, *, override_text: str | None = None) -> "Scenario | Scenario3d":
    """Read, type and validate a scenario; `override_text` is YAML merged on top (`--scenario-text`).

    A file with an `environment` key is a 3D scenario (`Scenario3d`), otherwise the 2D one of Sec. VI-A.
    """
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, "", "the top level must be a mapping")
    if override_text:
        extra = parse_yaml(override_text, "--scenario-text")
        if not isinstance(extra, dict):
            raise ConfigError("--scenario-text", "", "must be a mapping")
        data = merge(data, extra)
    problems: list = []  # every problem of the file in one pass (`twin check` prints them all)

    def finite(loaded):  # infinity means something only as a camera's far range ("no limit")
        problems.extend(ConfigError(path, key, f"must be a finite number, got {value}")
                        for key, value in infinite_values(loaded) if not key.endswith(".range[1]"))
        return loaded

    if "environment" in data:
        scenario3d = finite(load_typed(Scenario3d, {k: v for k, v in data.items()
                                                    if k not in ("source_path", "viewers_given")},
                                       file=path, problems=problems))
        scenario3d.source_path = str(Path(path).resolve())
        scenario3d.viewers_given = bool(scenario3d.viewers)
        if scenario3d.viewers and ({"virtual_camera", "region"} & set(data)):
            problems.append(ConfigError(path, "viewers", "give either viewers or virtual_camera and region, not both"))
        validate3d(scenario3d, file=path, earlier=problems)
        return scenario3d
    scenario = finite(load_typed(Scenario, data, file=path, problems=problems))
    validate(scenario, file=path, earlier=problems)
    return scenario


def validate(s: Scenario, *, file, earlier=()) -> None:
    """The checks types cannot express; raises every problem found (with the loader's, `earlier`), each a
    ConfigError naming the key. A check that needs another's value to be sound runs only when that one passed."""
    from .placement.polygon2d import polygon_problems

    need = Checks(file, earlier)
    cam = s.sensors.camera
    need(cam.focal > 0, "sensors.camera.focal", f"must be > 0, got {cam.focal}")
    if need(len(cam.pixel_size) == 2, "sensors.camera.pixel_size", "must be [u, v]"):
        need(all(v > 0 for v in cam.pixel_size), "sensors.camera.pixel_size", f"must be > 0, got {cam.pixel_size}")
    if need(isinstance(cam.fov_deg, list) and len(cam.fov_deg) == 2, "sensors.camera.fov_deg", "must be [Θ, Φ]"):
        need(all(0 < v < 180 for v in cam.fov_deg), "sensors.camera.fov_deg",
             f"each angle must lie strictly between 0 and 180 degrees, got {cam.fov_deg}")
    need(len(cam.range) == 2 and 0 <= cam.range[0] < cam.range[1], "sensors.camera.range",
         f"must be [near, far] with 0 <= near < far, got {cam.range}")
    need(s.seed >= 0, "seed", f"must be >= 0, got {s.seed}")
    bad = next((j for j, v in enumerate(s.region.vertices) if len(v) != 2), None)
    if need(bad is None, f"region.vertices[{bad}]",
            f"must be [x, y], got {s.region.vertices[bad] if bad is not None else ''}"):
        problems = polygon_problems(s.region.vertices) if s.region.vertices else ["is missing"]
        need(not problems, "region.vertices", f"the polygon {problems[0] if problems else ''}")
    need(s.region.density >= 0, "region.density", f"must be >= 0 px/m², got {s.region.density}")
    need(s.region.samples > 0, "region.samples", f"must be > 0, got {s.region.samples}")
    zb, zi = s.sensors.z_bounds, s.sensors.z_init
    if need(len(zb) == 2 and 0 < zb[0] < zb[1], "sensors.z_bounds",
            f"must be [low, high] with 0 < low < high, got {zb}"):
        need(len(zi) == 2 and zb[0] <= zi[0] <= zi[1] <= zb[1], "sensors.z_init",
             f"must be [low, high] inside z_bounds {zb}, got {zi}")
    need(s.sensors.max_count >= 1, "sensors.max_count", "must be >= 1")
    o = s.optimiser
    need(o.algorithm in ALGORITHMS, "optimiser.algorithm", f"must be one of {', '.join(ALGORITHMS)}, got {o.algorithm!r}")
    optimiser_checks(o, need)
    need.done()


def optimiser_checks(o: OptimiserSpec, need) -> None:
    """The optimiser's checks that 2D and 3D scenarios share (each checks its own `algorithm`)."""
    need(o.n >= 1, "optimiser.n", f"must be >= 1, got {o.n}")
    need(len(o.sigma0) == 2 and all(0 < v < math.inf for v in o.sigma0), "optimiser.sigma0",
         f"must be [metres, degrees], both > 0, got {o.sigma0}")
    need(len(o.gamma) == 2 and all(0 < v < math.inf for v in o.gamma), "optimiser.gamma",
         f"must be [metres, degrees], both > 0 (the refinement starts from it), got {o.gamma}")
    need(o.floor in ("std", "variance"), "optimiser.floor", f"must be 'std' or 'variance', got {o.floor!r}")
    need(o.species_init in ("random", "aimed"), "optimiser.species_init", "must be 'random' or 'aimed'")
    need(o.offspring >= 1, "optimiser.offspring", "must be >= 1")
    need(0 <= o.contribution_factor <= 1, "optimiser.contribution_factor",
         f"must lie in [0, 1] (T_c = factor / n), got {o.contribution_factor}")
    need(o.patience >= 1, "optimiser.patience", "must be >= 1")
    need(o.combination in ("max", "pnorm"), "optimiser.combination", f"must be 'max' or 'pnorm', got {o.combination!r}")
    need(o.p >= 1, "optimiser.p", "must be >= 1")
    need(o.target_npde is None or 0 <= o.target_npde < 1, "optimiser.target_npde",
         f"must be null or lie in [0, 1), got {o.target_npde}")


def scenario_summary(s) -> str:
    if isinstance(s, Scenario3d):
        fleet = ", ".join(f"{r.count} {r.type}" for r in s.fleet)
        if len(s.viewers) > 1:
            return (f"{s.name}: {len(s.environment.models)} models, {len(s.environment.boxes)} boxes, fleet {fleet}, "
                    f"{len(s.viewers)} viewers, {sum(v.region.samples for v in s.viewers)} samples")
        req = "the virtual camera's density" if s.region.density is None else f"{s.region.density / 1e6:g} Mpx/m²"
        return (f"{s.name}: {len(s.environment.models)} models, {len(s.environment.boxes)} boxes, fleet {fleet}, "
                f"{req}, {s.region.samples} samples")
    import shapely
    area = shapely.Polygon(s.region.vertices).area
    return (f"{s.name}: polygon of {len(s.region.vertices)} vertices, {area:.2f} m², "
            f"{s.region.density / 1e6:g} Mpx/m², {s.region.samples} samples, optimiser {s.optimiser.algorithm}")


# --- 3D scenarios (Sec. VI-B, VII) -----------------------------------------------------------------------------

@dataclass
class BoxSpec:
    """A box welded to the world."""

    name: str = "box"
    size: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])  # m
    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # centre, m
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # orientation, degrees
    rgba: list[float] = field(default_factory=lambda: [0.7, 0.7, 0.7, 1.0])


@dataclass
class ModelSpec:
    """A model file welded to the world: SDF/URDF, an OBJ mesh (vertex normals optional: twin computes face
    normals for a file without them) or a glTF/glb mesh."""

    file: str = ""  # package://twin_models/... or a path relative to the scenario file
    name: str = ""  # model instance name (default: from the file)
    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # m
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    scale: float = 1.0  # OBJ only: unit of the file in metres
    rgba: list[float] = field(default_factory=lambda: [0.7, 0.7, 0.7, 1.0])  # OBJ only


@dataclass
class Environment:
    models: list[ModelSpec] = field(default_factory=list)
    boxes: list[BoxSpec] = field(default_factory=list)


@dataclass
class Pose:
    """A camera pose: position and either a look-at point or roll-pitch-yaw of the optical frame (degrees)."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    look_at: list[float] | None = None  # m; the optical axis points here (image 'up' is world +z)
    rpy_deg: list[float] | None = None  # of Drake's camera frame (+z forward, +y down) in W


@dataclass
class VirtualCameraSpec:
    """The user's virtual camera s_v (Sec. I): where it looks defines the region of interest."""

    camera: CameraSpec = field(default_factory=lambda: CameraSpec(1000.0, [1.0, 1.0], [35.0, 30.0]))
    pose: Pose = field(default_factory=Pose)


@dataclass
class RobotSpec:
    """A kind of robot in the fleet: `count` of them, each with one RGB-D camera."""

    type: str = "aerial"  # ground (x, y, yaw on the floor) | aerial (x, y, z, yaw)
    count: int = 1
    camera: CameraSpec = field(default_factory=lambda: CameraSpec(531.0, [1.0, 1.0], [62.0, 48.0], [0.5, 5.0]))
    camera_height: float = 0.45  # ground: optical centre above the floor, m (aerial: below the body centre)
    camera_tilt_deg: float = 0.0  # pitch of the optical axis above the horizontal, degrees
    camera_roll_deg: float = 0.0  # turn of the camera about its optical axis: 90 = portrait (tall subjects)
    clearance: float = 0.1  # extra distance kept from obstacles beyond the robot's own radius, m
    z_bounds: list[float] = field(default_factory=lambda: [0.5, 3.0])  # aerial altitude range, m
    # [[xmin, ymin], [xmax, ymax]], m (default: the scene's extent); `auto`: where the robot fits (free space)
    xy_bounds: list[list[float]] | str = field(default_factory=list)
    # [x, y, (z,) yaw_deg] per robot; `auto`: free places behind the virtual camera, facing it (free_space.py)
    starts: list[list[float]] | str = field(default_factory=list)


@dataclass
class Region3dSpec:
    """The region of interest: what the virtual camera sees (eq. 9), optionally clipped to a box."""

    density: float | None = None  # px/m² everywhere; None: the virtual camera's own density (eq. 2)
    box: list[float] | None = None  # [xmin, ymin, zmin, xmax, ymax, zmax] in m
    samples: int = 2000  # m of eq. (9)
    all_surfaces: bool = False  # with a box: sample every surface in it by area, not only what s_v sees


@dataclass
class ViewerSpec:
    """One of several virtual cameras (`viewers`), each with its own region and required density. One fleet
    serves all of them through eq. (9)'s weighted samples: viewer k's samples weigh weight_k / m_k, so its share
    of the NPDE is weight_k / sum(weights) whatever its number of samples."""

    name: str = ""  # default: viewer<k>
    camera: CameraSpec = field(default_factory=lambda: CameraSpec(1000.0, [1.0, 1.0], [35.0, 30.0]))
    pose: Pose = field(default_factory=Pose)
    region: Region3dSpec = field(default_factory=Region3dSpec)
    weight: float = 1.0


@dataclass
class MissionSpec:
    """The closed loop of Sec. VI-B (`twin run --map unknown`): mapping, optimising, moving."""

    map_resolution: float = 0.1  # OctoMap leaf size, m (paper's [11])
    depth_noise: bool = True  # Kinect depth noise and quantisation (BUILD_NOTES.md, "Perception and map")
    cc_iterations: int = 25  # CC iterations between two moves (paper)
    max_rounds: int = 40  # optimise-move rounds at most (a safety cap: CC's own stop rule ends the loop)
    max_sim_time_s: float = 1200.0  # the mission ends after this much simulated time
    capture_period_s: float = 0.5  # simulated time between two depth images of a moving robot
    step_s: float = 0.1  # s of simulated time: the mission reads, guards and checks the simulated fleet this often
    ground_speed: float = 0.4  # m/s (a Create drives at up to 0.5)
    aerial_speed: float = 0.5  # m/s
    acceleration: float = 0.5  # m/s²
    yaw_rate_deg: float = 90.0  # deg/s
    robot_margin: float = 0.15  # m kept between two robots' bodies while they move
    # the map asks this much more density than the truth would: a layout tuned to the map's samples sits at
    # their threshold, and the true samples (other points, centimetres off) then fall just short
    map_density_margin: float = 1.05
    lidar_height: float | None = 0.15  # m: ground robots' planar laser scanner (paper, Sec. VI-B, VII); None: none


@dataclass
class Scenario3d:
    """A 3D scenario: a Drake scene, a heterogeneous fleet, a virtual camera and a region."""

    name: str = "scenario3d"
    description: str = ""
    seed: int = 0
    environment: Environment = field(default_factory=Environment)
    fleet: list[RobotSpec] = field(default_factory=list)
    virtual_camera: VirtualCameraSpec = field(default_factory=VirtualCameraSpec)
    region: Region3dSpec = field(default_factory=Region3dSpec)
    # several virtual cameras instead of virtual_camera + region; the loader always fills it (one viewer: those
    # two), and then points virtual_camera and region at the first viewer's
    viewers: list[ViewerSpec] = field(default_factory=list)
    viewers_given: bool = False  # set by the loader: the file has `viewers` (problems name viewers[k]...)
    # the paper's 3D values (Sec. VI-B: patience 100, stop below 1 %); new species aimed at the worst-covered
    # samples (beyond the paper: a random pose in a large scene rarely sees the region at all)
    optimiser: OptimiserSpec = field(default_factory=lambda: OptimiserSpec(patience=100, target_npde=0.01,
                                                                           species_init="aimed"))
    mission: MissionSpec = field(default_factory=MissionSpec)
    source_path: str = ""  # set by the loader: the scenario file (resolves relative paths)


ROBOT_TYPES = ("ground", "aerial")


def validate3d(s: Scenario3d, *, file, earlier=()) -> None:
    """The checks types cannot express, for a 3D scenario (files are checked when the diagram is built); raises
    every problem found, with the loader's (`earlier`), as `validate` does."""
    need = Checks(file, earlier)
    the_viewers(s)

    need(s.seed >= 0, "seed", f"must be >= 0, got {s.seed}")

    def camera_ok(cam: CameraSpec, key: str):
        need(cam.focal > 0, f"{key}.focal", f"must be > 0, got {cam.focal}")
        need(len(cam.pixel_size) == 2 and all(v > 0 for v in cam.pixel_size), f"{key}.pixel_size",
             f"must be [u, v] > 0, got {cam.pixel_size}")
        if not isinstance(cam.fov_deg, list):  # one horizontal angle: the vertical one from the image's aspect
            if not (need(0 < cam.fov_deg < 180, f"{key}.fov_deg",
                         f"must lie strictly between 0 and 180 degrees, got {cam.fov_deg}") and
                    need(cam.resolution is not None and len(cam.resolution) == 2 and min(cam.resolution) >= 2,
                         f"{key}.fov_deg", "one angle is the horizontal field of view; the vertical one needs "
                         "`resolution: [width, height]` (or give both angles, [horizontal, vertical])") and
                    len(cam.pixel_size) == 2 and all(v > 0 for v in cam.pixel_size)):
                return
            cam.fov_deg = [cam.fov_deg, vertical_fov_deg(cam.fov_deg, cam.resolution, cam.pixel_size)]
        need(len(cam.fov_deg) == 2 and all(0 < v < 180 for v in cam.fov_deg), f"{key}.fov_deg",
             f"must be [Θ, Φ] strictly between 0 and 180 degrees, got {cam.fov_deg}")
        need(len(cam.range) == 2 and 0 <= cam.range[0] < cam.range[1], f"{key}.range",
             f"must be [near, far] with 0 <= near < far, got {cam.range}")
        need(cam.resolution is None or (len(cam.resolution) == 2 and min(cam.resolution) >= 2),
             f"{key}.resolution", f"must be [width, height] >= 2 px, got {cam.resolution}")

    need(bool(s.environment.models or s.environment.boxes), "environment", "is empty: give models or boxes")
    for i, m in enumerate(s.environment.models):
        need(bool(m.file), f"environment.models[{i}].file", "is missing")
        need(len(m.xyz) == 3 and len(m.rpy_deg) == 3, f"environment.models[{i}]", "xyz and rpy_deg need 3 values")
        need(m.scale > 0, f"environment.models[{i}].scale", "must be > 0")
    for i, b in enumerate(s.environment.boxes):
        need(len(b.size) == 3 and all(v > 0 for v in b.size), f"environment.boxes[{i}].size",
             f"must be 3 positive lengths, got {b.size}")
    need(len(s.fleet) > 0 and sum(r.count for r in s.fleet) > 0, "fleet", "is empty: give at least one robot")
    for i, r in enumerate(s.fleet):
        key = f"fleet[{i}]"
        known = need(r.type in ROBOT_TYPES, f"{key}.type",
                     f"unknown robot type {r.type!r} (known: {', '.join(ROBOT_TYPES)})")
        need(r.count >= 0, f"{key}.count", "must be >= 0")
        camera_ok(r.camera, f"{key}.camera")
        need(len(r.z_bounds) == 2 and 0 < r.z_bounds[0] < r.z_bounds[1], f"{key}.z_bounds",
             f"must be [low, high] with 0 < low < high, got {r.z_bounds}")
        if isinstance(r.xy_bounds, str):
            need(r.xy_bounds == "auto", f"{key}.xy_bounds", f"must be [[xmin, ymin], [xmax, ymax]] or auto, got "
                 f"{r.xy_bounds!r}")
        else:
            need(not r.xy_bounds or (len(r.xy_bounds) == 2 and all(len(v) == 2 for v in r.xy_bounds) and
                                     r.xy_bounds[0][0] < r.xy_bounds[1][0] and r.xy_bounds[0][1] < r.xy_bounds[1][1]),
                 f"{key}.xy_bounds", "must be [[xmin, ymin], [xmax, ymax]] with min < max, or auto")
        dims = 3 if r.type == "ground" else 4
        if isinstance(r.starts, str):
            need(r.starts == "auto", f"{key}.starts", f"must be a list of [x, y, (z,) yaw_deg] or auto, got "
                 f"{r.starts!r}")
        elif known and need(not r.starts or len(r.starts) == r.count, f"{key}.starts",
                            f"needs one start per robot ({r.count})"):  # a start's length depends on the type
            for j, st in enumerate(r.starts):
                need(len(st) == dims, f"{key}.starts[{j}]", f"a {r.type} start is {dims} numbers")
    for k, v in enumerate(s.viewers):
        cam_key, region_key = viewer_keys(s, k)
        camera_ok(v.camera, f"{cam_key}.camera")
        p = v.pose
        need(len(p.xyz) == 3, f"{cam_key}.pose.xyz", "needs 3 values")
        need((p.look_at is None) != (p.rpy_deg is None), f"{cam_key}.pose", "give exactly one of look_at, rpy_deg")
        if p.look_at is not None:
            need(len(p.look_at) == 3 and any(a != b for a, b in zip(p.look_at, p.xyz)), f"{cam_key}.pose.look_at",
                 "needs 3 values, away from xyz")
        rg = v.region
        need(rg.density is None or rg.density >= 0, f"{region_key}.density", f"must be >= 0 px/m², got {rg.density}")
        need(rg.samples > 0, f"{region_key}.samples", "must be > 0")
        need(rg.box is None or (len(rg.box) == 6 and all(rg.box[k] < rg.box[k + 3] for k in range(3))),
             f"{region_key}.box", "must be [xmin, ymin, zmin, xmax, ymax, zmax] with min < max")
        need(not rg.all_surfaces or rg.box is not None, f"{region_key}.all_surfaces", f"needs {region_key}.box")
        need(v.weight > 0, f"viewers[{k}].weight", f"must be > 0, got {v.weight}")
    o = s.optimiser
    need(o.algorithm in ("cc", "glob"), "optimiser.algorithm", f"3D supports cc and glob, got {o.algorithm!r}")
    optimiser_checks(o, need)
    ms = s.mission
    for key in ("map_resolution", "cc_iterations", "max_rounds", "max_sim_time_s", "capture_period_s", "step_s",
                "ground_speed", "aerial_speed", "acceleration", "yaw_rate_deg"):
        need(getattr(ms, key) > 0, f"mission.{key}", f"must be > 0, got {getattr(ms, key)}")
    need(ms.robot_margin >= 0, "mission.robot_margin", f"must be >= 0, got {ms.robot_margin}")
    need(ms.map_density_margin >= 1.0, "mission.map_density_margin", f"must be >= 1, got {ms.map_density_margin}")
    need(ms.lidar_height is None or 0 < ms.lidar_height < 0.5, "mission.lidar_height",
         f"must be null or within the ground robot's body (0, 0.5) m, got {ms.lidar_height}")
    need.done()
