"""The camera model and the pixel density of Sec. III, eq. (1)-(3).

Conventions: Drake's camera frame C (+z forward along the optical axis, +x right, +y down in the image). A pose
`X_WC` is a `pydrake.math.RigidTransform` or a 4x4 homogeneous matrix. Points and normals are (N, 3) arrays in
the world frame W; densities are pixels per unit² of the points' unit (px/m² for points in metres).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# Half-angles of the small pyramid of vision (rad). Eq. (3) makes the result independent of them as long as
# the footprint stays locally planar; 1e-3 rad keeps the corners' arithmetic far from round-off.
DEFAULT_HALF_ANGLE = 1e-3


@dataclass(frozen=True)
class Camera:
    """A pinhole camera on a discrete sensor matrix (Sec. III). `focal` and `pixel_size` share a unit (the paper's
    2D camera: 10 mm and 10 µm; the Kinect: 531 px and 1 px); `fov_deg` = (Θ, Φ), full horizontal (about the
    camera's y) and vertical fields of view; `range` = (near, far) along the optical axis (Drake's DepthRange)."""

    focal: float
    pixel_size: tuple[float, float] = (1.0, 1.0)
    fov_deg: tuple[float, float] = (62.0, 48.0)
    range: tuple[float, float] = (0.0, math.inf)
    resolution: tuple[int, int] | None = None  # (width, height) of rendered images; None: from f and the FOV

    def __post_init__(self):
        u, v = self.pixel_size
        theta, phi = self.fov_deg
        near, far = self.range
        if not self.focal > 0:
            raise ValueError(f"focal must be > 0, got {self.focal}")
        if not (u > 0 and v > 0):
            raise ValueError(f"pixel_size must be > 0, got {self.pixel_size}")
        if not (0 < theta < 180 and 0 < phi < 180):
            raise ValueError(f"fov_deg must lie in (0, 180), got {self.fov_deg}")
        if not (0 <= near < far):
            raise ValueError(f"range must satisfy 0 <= near < far, got {self.range}")

    @property
    def tan_half_fov(self) -> tuple[float, float]:
        """(tan(Θ/2), tan(Φ/2))."""
        return (math.tan(math.radians(self.fov_deg[0]) / 2), math.tan(math.radians(self.fov_deg[1]) / 2))

    @property
    def axial_density_coefficient(self) -> float:
        """f²/(uv): the density at unit distance on the optical axis of a fronto-parallel surface."""
        return self.focal**2 / (self.pixel_size[0] * self.pixel_size[1])

    def image_size(self) -> tuple[int, int]:
        """(width, height) in pixels: `resolution` if given, else implied by f, pixel size and field of view."""
        if self.resolution is not None:
            return (int(self.resolution[0]), int(self.resolution[1]))
        tx, ty = self.tan_half_fov
        return (max(1, round(2 * self.focal * tx / self.pixel_size[0])),
                max(1, round(2 * self.focal * ty / self.pixel_size[1])))


def as_matrix(X_WC) -> np.ndarray:
    """A 4x4 homogeneous matrix from a RigidTransform or an array."""
    if hasattr(X_WC, "GetAsMatrix4"):
        return np.asarray(X_WC.GetAsMatrix4())
    M = np.asarray(X_WC, dtype=float)
    if M.shape != (4, 4):
        raise ValueError(f"X_WC must be a RigidTransform or a 4x4 matrix, got shape {M.shape}")
    return M


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def pyramid_rotations(dtheta_half: float, dphi_half: float) -> np.ndarray:
    """The four extrinsic rotations that turn r0 into the pyramid edges r1..r4 (Sec. III), shape (4, 3, 3).

    r1 = (+∂θ/2, +∂φ/2), r2 = (+∂θ/2, -∂φ/2), r3 = (-∂θ/2, +∂φ/2), r4 = (-∂θ/2, -∂φ/2), so that p1p4 and p2p3
    are the diagonals of eq. (1). ∂θ turns about the camera's y axis (horizontal), ∂φ about its x axis.
    """
    signs = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    return np.stack([_rot_y(a * dtheta_half) @ _rot_x(b * dphi_half) for a, b in signs])


def footprint_area(r0_C: np.ndarray, n_C: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """Eq. (1): area a(s, p) of the footprint ∂f cut by the pyramid around r0 on the tangent plane at p.

    r0_C: (3, N) vectors from the camera to the points p, in C (component-major: one row per axis, which keeps
    every vector operation on contiguous memory); n_C: (3, N) unit normals in C; rotations: (4, 3, 3) from
    `pyramid_rotations`. The corners are p_k = δ_k r_k with δ_k = (p·n)/(r_k·n); the area is
    ‖p1p4‖‖p2p3‖ sin(φ)/2, computed as half the norm of the diagonals' cross product.
    Returns (N,) areas; NaN where a pyramid edge misses the plane (grazing view, unbounded footprint).
    """
    # The four edges in one BLAS product; then row-wise arithmetic on (N,) arrays, which stays in cache.
    r = rotations.reshape(12, 3) @ r0_C
    nx, ny, nz = n_C
    p_dot_n = r0_C[0] * nx + r0_C[1] * ny + r0_C[2] * nz
    corners = []
    valid = np.ones(r0_C.shape[1], dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(4):
            rx, ry, rz = r[3 * k], r[3 * k + 1], r[3 * k + 2]
            delta = p_dot_n / (rx * nx + ry * ny + rz * nz)
            valid &= delta > 0
            corners.append((delta * rx, delta * ry, delta * rz))
    (x1, y1, z1), (x2, y2, z2), (x3, y3, z3), (x4, y4, z4) = corners
    ax, ay, az = x4 - x1, y4 - y1, z4 - z1  # p1p4
    bx, by, bz = x3 - x2, y3 - y2, z3 - z2  # p2p3
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    area = 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)
    area[~valid] = np.nan
    return area


def pixel_count(camera: Camera, dtheta_half: float, dphi_half: float) -> float:
    """Eq. (3): ρ = 4 f² tan(∂θ/2) tan(∂φ/2) / (uv), the pixels inside the pyramid of vision."""
    u, v = camera.pixel_size
    return 4.0 * camera.focal**2 * math.tan(dtheta_half) * math.tan(dphi_half) / (u * v)


def in_field_of_view(camera: Camera, p_CQ: np.ndarray) -> np.ndarray:
    """(N,) bool for (3, N) points in C: in front of the camera, inside its Θ x Φ field of view and depth range."""
    x, y, z = p_CQ
    tx, ty = camera.tan_half_fov
    near, far = camera.range
    return (z > 0) & (np.abs(x) <= tx * z) & (np.abs(y) <= ty * z) & (z >= near) & (z <= far)


def pixel_density(camera: Camera, X_WC, points_W, normals_W, *, dtheta_half: float = DEFAULT_HALF_ANGLE,
                  dphi_half: float = DEFAULT_HALF_ANGLE) -> np.ndarray:
    """Pixel density d(s, p) = ρ / a(s, p) of eq. (2)-(3) at (N, 3) points p_WQ with unit normals n_W, for a
    camera at X_WC (RigidTransform or 4x4): (N,) px per unit², 0 behind the camera, outside its field of view
    or range, or on surfaces facing away. Occlusion (v of eq. 2) is the caller's."""
    p_WQ = np.atleast_2d(np.asarray(points_W, dtype=float)).T
    n_W = np.atleast_2d(np.asarray(normals_W, dtype=float)).T
    return pixel_density_many(camera, as_matrix(X_WC)[None], np.ascontiguousarray(p_WQ), np.ascontiguousarray(n_W),
                              dtheta_half=dtheta_half, dphi_half=dphi_half)[0]


def pixel_density_many(camera: Camera, X_WC: np.ndarray, p_WQ: np.ndarray, n_W: np.ndarray, *,
                       dtheta_half: float = DEFAULT_HALF_ANGLE, dphi_half: float = DEFAULT_HALF_ANGLE) -> np.ndarray:
    """Eq. (2)-(3) for K poses of one camera at once: X_WC (K, 4, 4), points and normals (3, N); (K, N).
    Eq. (1) runs once over the K poses' samples in view, which spares numpy's per-call cost on small arrays."""
    R_CW = X_WC[:, :3, :3].transpose(0, 2, 1)
    p_CQ = (R_CW @ (p_WQ[None] - X_WC[:, :3, 3:4])).transpose(1, 0, 2)  # (3, K, N)
    n_C = (R_CW @ n_W).transpose(1, 0, 2)
    density = np.zeros(p_CQ.shape[1:])
    facing = p_CQ[0] * n_C[0] + p_CQ[1] * n_C[1] + p_CQ[2] * n_C[2] < 0
    ok = in_field_of_view(camera, p_CQ) & facing
    if not ok.any():
        return density
    area = footprint_area(p_CQ[:, ok], n_C[:, ok], _rotations(dtheta_half, dphi_half))
    with np.errstate(invalid="ignore", divide="ignore"):
        d = pixel_count(camera, dtheta_half, dphi_half) / area
    d[~np.isfinite(d)] = 0.0
    density[ok] = d
    return density


@functools.lru_cache(maxsize=16)
def _rotations(dtheta_half: float, dphi_half: float) -> np.ndarray:
    return pyramid_rotations(dtheta_half, dphi_half)
