"""The two-dimensional target of Sec. VI-A: a polygon on the floor seen by downward cameras.

Samples uniform over the polygon's area (eq. 9's i_j), and the physical limit: the largest floor area one
camera can cover at a required density, which bounds the number of sensors from below.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .camera import Camera, pixel_density_many
from .cost import Region, uniform_required_density
from .species import pose_downward


def polygon_problems(vertices) -> list[str]:
    """What is wrong with a polygon given as [[x, y], ...], as short phrases (empty if it is usable)."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        return ["must be a list of [x, y] pairs"]
    if len(v) < 3:
        return [f"needs at least 3 vertices, got {len(v)}"]
    if not np.isfinite(v).all():
        return ["has non-finite coordinates"]
    ring = shapely.LinearRing(v)
    if not ring.is_simple:
        return ["is self-intersecting"]
    if shapely.Polygon(v).area <= 0:
        return ["has zero area"]
    return []


def sample_polygon(vertices, m: int, rng: np.random.Generator) -> np.ndarray:
    """(m, 3) points uniform over the polygon's area on the plane z = 0 (rejection sampling in its box)."""
    poly = shapely.Polygon(vertices)
    xmin, ymin, xmax, ymax = poly.bounds
    out = np.empty((0, 2))
    while len(out) < m:
        xy = rng.uniform((xmin, ymin), (xmax, ymax), size=(2 * m, 2))
        out = np.vstack([out, xy[shapely.contains_xy(poly, xy[:, 0], xy[:, 1])]])
    return np.column_stack([out[:m], np.zeros(m)])


def polygon_region(vertices, *, m: int, density: float, rng: np.random.Generator) -> Region:
    """The region of Sec. VI-A: m floor samples, normals +z, a uniform required density (px/m²)."""
    points = sample_polygon(vertices, m, rng)
    normals = np.tile([0.0, 0.0, 1.0], (m, 1))
    return Region(points, normals, uniform_required_density(m, density), area=shapely.Polygon(vertices).area)


@dataclass(frozen=True)
class CoverageLimit:
    """The best single camera: it covers `area` (m²) at the required density from altitude `z` (m)."""

    density: float
    area: float
    z: float


def covered_area(camera: Camera, z: float, density: float, *, cell: float) -> float:
    """Floor area (m²) where a downward camera at altitude z reaches `density`, on a grid of `cell` m.

    Uses the model's own off-axis fall-off (eq. 1-3), not the ideal rectangle.
    """
    tx, ty = camera.tan_half_fov
    hx, hy = z * tx, z * ty
    gx = np.arange(-hx + cell / 2, hx, cell)
    gy = np.arange(-hy + cell / 2, hy, cell)
    xx, yy = np.meshgrid(gx, gy)
    p_WQ = np.vstack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    n_W = np.zeros_like(p_WQ)
    n_W[2] = 1.0
    d = pixel_density_many(camera, pose_downward(0.0, 0.0, z, 0.0)[None], p_WQ, n_W)[0]
    return float((d >= density).sum()) * cell * cell


def single_camera_limit(camera: Camera, density: float, *, z_bounds=(0.05, 10.0), cell: float = 0.005
                        ) -> CoverageLimit:
    """A_1(d): maximise `covered_area` over the altitude (a coarse scan, then scipy's bounded Brent search)."""
    from scipy.optimize import minimize_scalar
    zs = np.linspace(*z_bounds, 60)
    k = int(np.argmax([covered_area(camera, z, density, cell=cell * 4) for z in zs]))
    lo, hi = zs[max(k - 1, 0)], zs[min(k + 1, len(zs) - 1)]
    z = float(minimize_scalar(lambda z: -covered_area(camera, z, density, cell=cell), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-6 * (hi - lo)}).x)
    return CoverageLimit(density=density, area=covered_area(camera, z, density, cell=cell), z=z)


def sensor_lower_bound(region_area: float, limit: CoverageLimit) -> int:
    """⌈A / A_1(d)⌉: no fewer cameras can cover the region at the required density."""
    if limit.area <= 0:
        return 0
    return int(math.ceil(region_area / limit.area - 1e-9))
