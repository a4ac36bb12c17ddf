"""Sensor types: how a species' parameters s become a camera pose X_WC (Sec. V-B, heterogeneous species). Each
type owns its camera, its search box (which normalises σ and γ), its angles, its starts and its count."""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from .camera import Camera


def rot_z(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# Camera looking straight down: camera +z = world -z, camera +x = world +x, camera +y = world -y.
R_DOWN = np.diag([1.0, -1.0, -1.0])


def pose_downward(x: float, y: float, z: float, theta: float) -> np.ndarray:
    """X_WC (4x4) of a camera at (x, y, z) looking straight down, yawed by theta about world z."""
    X_WC = np.eye(4)
    X_WC[:3, :3] = rot_z(theta) @ R_DOWN
    X_WC[:3, 3] = (x, y, z)
    return X_WC


class SensorType(abc.ABC):
    """A kind of sensor a species can be: subclasses define `names`, bounds, `X_WC` and `sample_initial`."""

    name: str
    kind: str
    camera: Camera
    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray
    max_count: int
    names: tuple[str, ...]  # the parameters, in order

    @property
    def dim(self) -> int:
        return len(self.lower)

    def to_unit(self, params) -> np.ndarray:
        """Physical parameters -> the normalised box [0, 1]^N in which CMA-ES works."""
        return (np.asarray(params, float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u) -> np.ndarray:
        return self.lower + np.asarray(u, float) * (self.upper - self.lower)

    @abc.abstractmethod
    def X_WC(self, params) -> np.ndarray:
        """The camera pose (4x4) for physical parameters `params`."""

    @abc.abstractmethod
    def sample_initial(self, rng: np.random.Generator) -> np.ndarray:
        """A random physical parameter vector for a new species (Alg. 1 lines 1 and 20)."""

    def feasible(self, params) -> bool:
        """Whether a sensor may stand at `params` (collision-free); the 2D cameras always may."""
        return True

    def aim(self, p_W: np.ndarray, n_W: np.ndarray, required: float, rng: np.random.Generator,
            spread: float = 0.0):
        """Parameters of a pose looking at p_W (normal n_W) from where it reaches the `required` density, the
        stand-off turned up to `spread` rad off the normal; None if this type cannot (a random start then)."""
        return None

    def xyz_rpy_deg(self, params) -> tuple[list[float], list[float]]:
        """The camera's position and roll-pitch-yaw (degrees, Drake's RollPitchYaw convention) for reports."""
        from pydrake.math import RollPitchYaw, RotationMatrix
        X = self.X_WC(params)
        rpy = RollPitchYaw(RotationMatrix(X[:3, :3])).vector()
        return [float(v) for v in X[:3, 3]], [float(math.degrees(a)) for a in rpy]


def unit_steps(sensor_type: SensorType, steps_m_deg: tuple[float, float]) -> np.ndarray:
    """A step given in physical units, (m, degrees), as a fraction of each parameter's range (the normalised
    box CMA-ES works in): the periodic parameters are angles, the others lengths."""
    metres, degrees = steps_m_deg
    physical = np.where(sensor_type.periodic, math.radians(degrees), metres)
    return physical / (sensor_type.upper - sensor_type.lower)


class JointParams:
    """Several sensors' parameters as one vector of their concatenated normalised boxes, for the optimisers that
    move every sensor at once (Glob, the polish)."""

    def __init__(self, types):
        self.types = list(types)
        self.cuts = np.cumsum([0] + [t.dim for t in self.types])
        self.periodic = np.concatenate([t.periodic for t in self.types]) if self.types else np.zeros(0, bool)

    def encode(self, params) -> np.ndarray:
        return np.concatenate([t.to_unit(q) for t, q in zip(self.types, params)]) if self.types else np.zeros(0)

    def decode(self, u) -> list[np.ndarray]:
        u = np.asarray(u, float)
        return [t.from_unit(u[self.cuts[i]:self.cuts[i + 1]]) for i, t in enumerate(self.types)]


@dataclass
class DownwardCamera2D(SensorType):
    """Sec. VI-A: a camera hovering over a floor, looking straight down, s = [x, y, z, θ] in `xy_bounds`,
    `z_bounds` and [0, 2π) (wraps); a new species starts uniform in `init_polygon`, `z_init` and θ."""

    camera: Camera
    xy_bounds: tuple[tuple[float, float], tuple[float, float]]
    z_bounds: tuple[float, float]
    z_init: tuple[float, float]
    init_polygon: list[tuple[float, float]]
    max_count: int = 64
    name: str = "camera"
    kind: str = "aerial"
    names: tuple[str, ...] = ("x", "y", "z", "theta")
    _shape: shapely.Polygon = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        (x0, y0), (x1, y1) = self.xy_bounds
        self.lower = np.array([x0, y0, self.z_bounds[0], 0.0])
        self.upper = np.array([x1, y1, self.z_bounds[1], 2.0 * math.pi])
        self.periodic = np.array([False, False, False, True])
        self._shape = shapely.Polygon(self.init_polygon)

    def X_WC(self, params) -> np.ndarray:
        x, y, z, theta = params
        return pose_downward(x, y, z, theta)

    def sample_initial(self, rng: np.random.Generator) -> np.ndarray:
        xmin, ymin, xmax, ymax = self._shape.bounds
        while True:
            x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
            if shapely.contains_xy(self._shape, x, y):
                break
        return np.array([x, y, rng.uniform(*self.z_init), rng.uniform(0.0, 2.0 * math.pi)])


class RobotCamera(SensorType):
    """A robot of the 3D fleet (Sec. VI-B): ground s = [x, y, yaw], aerial s = [x, y, z, yaw]; `X_BC` is the
    camera on the body; `free(kind, params)` whether the robot fits there (the exact check on the true geometry,
    `plant.clearance.ClearanceChecker.free`, or the map's planning world); the optimisers never take a pose
    that does not fit."""

    def __init__(self, *, name: str, kind: str, camera: Camera, X_BC: np.ndarray, xy_bounds, z_bounds=None,
                 max_count: int, free=None):
        self.name, self.kind, self.camera = name, kind, camera
        self.X_BC = np.asarray(X_BC, float)
        self.max_count = int(max_count)
        (x0, y0), (x1, y1) = xy_bounds
        if kind == "ground":
            self.names = ("x", "y", "yaw")
            self.lower, self.upper = np.array([x0, y0, 0.0]), np.array([x1, y1, 2 * math.pi])
            self.periodic = np.array([False, False, True])
        else:
            self.names = ("x", "y", "z", "yaw")
            self.lower = np.array([x0, y0, z_bounds[0], 0.0])
            self.upper = np.array([x1, y1, z_bounds[1], 2 * math.pi])
            self.periodic = np.array([False, False, False, True])
        self._free = free

    def X_WB(self, params) -> np.ndarray:
        X = np.eye(4)
        yaw = params[-1]
        X[:3, :3] = rot_z(yaw)
        X[:3, 3] = (params[0], params[1], 0.0 if self.kind == "ground" else params[2])
        return X

    def X_WC(self, params) -> np.ndarray:
        return self.X_WB(params) @ self.X_BC

    def feasible(self, params) -> bool:
        return True if self._free is None else bool(self._free(self.kind, np.asarray(params)))

    def sample_initial(self, rng: np.random.Generator) -> np.ndarray:
        for _ in range(10000):
            p = rng.uniform(self.lower, self.upper)
            if self.feasible(p):
                return p
        raise RuntimeError(f"no collision-free pose found for a {self.kind} robot in its bounds")

    def aim(self, p_W, n_W, required, rng, spread: float = 0.0):
        """Stand off the surface along its horizontal normal (on a floor or ceiling: any side), turned by up to
        ±`spread`, at 0.5-0.9 of the distance where the on-axis density is `required` (times sqrt(cos) of the
        turn, as eq. 2 falls with the cosine), at the point's height (aerial), facing it, jittered sideways."""
        if not 0.0 <= spread < math.pi / 2:
            raise ValueError(f"spread must lie in [0, pi/2) rad, got {spread}")
        if required <= 0:
            return None
        near, far = self.camera.range
        reach = math.sqrt(self.camera.axial_density_coefficient / required)
        n_xy = np.asarray(n_W[:2], float)
        if np.linalg.norm(n_xy) < 0.3:  # a floor or ceiling: come from any side
            a = rng.uniform(0, 2 * math.pi)
            n_xy = np.array([math.cos(a), math.sin(a)])
        n_xy = n_xy / np.linalg.norm(n_xy)
        for _ in range(20):
            u_xy, r = n_xy, reach
            if spread > 0:  # draws nothing at 0, so CC's species start as they always have
                a = rng.uniform(-spread, spread)
                u_xy, r = rot_z(a)[:2, :2] @ n_xy, reach * math.sqrt(math.cos(a))
            d = float(np.clip(r * rng.uniform(0.5, 0.9), 1.1 * near, 0.9 * min(far, 1e9)))
            side = rng.normal(0, 0.3, 2)
            xy = p_W[:2] + u_xy * d + side * (reach * 0.2)
            yaw = math.atan2(p_W[1] - xy[1], p_W[0] - xy[0]) % (2 * math.pi)
            if self.kind == "ground":
                params = np.array([xy[0], xy[1], yaw])
            else:
                z = p_W[2] - self.X_BC[2, 3] + rng.normal(0, 0.1)
                params = np.array([xy[0], xy[1], z, yaw])
            params = np.clip(params, self.lower, self.upper)
            if self.feasible(params):
                return params
        return None
