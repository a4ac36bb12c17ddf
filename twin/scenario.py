"""Scenario files: typed data (dataclasses) loaded from YAML, validated once (scenario_checks.py), turned into a
placement problem.

Every field has a default and a comment giving its meaning and unit. `load_scenario` raises `ConfigError`
("FILE: key.path: problem") for anything wrong, which the CLI prints as one line with exit status 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from .typed_yaml import ConfigError, infinite_values, load_typed, merge, parse_yaml, raise_problems, read_yaml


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
    # beyond the paper: after Alg. 1, its incumbent refined (`refinement.refined`: on a 3D fleet the swap, the joint
    # polish and its other starts), within a few times Alg. 1's densities; skipped when CC stopped at the target
    refine: bool = True
    # beyond the paper: while the target is missed, Alg. 1 and the refinement again from this many further seeds;
    # the lowest on the validation samples is kept (`refinement.best_of_starts`; BUILD_NOTES.md, "Restarts")
    restarts: int = 2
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
    """Read, type and validate a scenario; `override_text` is YAML merged on top (`--scenario-text`). Every
    problem of the file is raised at once (`read_scenario`)."""
    scenario, problems = read_scenario(path, override_text=override_text)
    raise_problems(problems)
    return scenario


def read_scenario(path, *, override_text: str | None = None) -> "tuple[Scenario | Scenario3d, list]":
    """The scenario, each bad value at its default, and the file's problems (ConfigErrors), all in one pass;
    a file that does not parse raises. A file with an `environment` key is a 3D scenario (`Scenario3d`),
    otherwise the 2D one of Sec. VI-A."""
    from .scenario_checks import scene_sound, validate, validate3d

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
        problems = validate3d(scenario3d, file=path, earlier=problems)
        for cam in [r.camera for r in scenario3d.fleet] + [v.camera for v in scenario3d.viewers]:
            # one horizontal angle: the vertical one from the aspect (once the camera's values are sound)
            if not isinstance(cam.fov_deg, list) and scene_sound(problems):
                cam.fov_deg = [cam.fov_deg, vertical_fov_deg(cam.fov_deg, cam.resolution, cam.pixel_size)]
        return scenario3d, problems
    scenario = finite(load_typed(Scenario, data, file=path, problems=problems))
    return scenario, validate(scenario, file=path, earlier=problems)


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
