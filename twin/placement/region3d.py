"""The 3D region of interest (Sec. IV, eq. 9): where rays through uniform pixels of the virtual camera hit the
scene, with normals, optionally in a box (Fig. 6); or, beyond the paper, every surface in the box by area."""
from __future__ import annotations

import numpy as np

from .camera import Camera, as_matrix, pixel_density
from .cost import Region, uniform_required_density
from .visibility import cast_rays


class RegionError(ValueError):
    """The region is empty: the virtual camera sees no surface, or the box holds none."""


def in_box(points: np.ndarray, box) -> np.ndarray:
    lo, hi = np.asarray(box[:3]), np.asarray(box[3:])
    return np.all((points >= lo) & (points <= hi), axis=1)


def pixel_rays(camera: Camera, X_WV, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n rays through pixel positions uniform over the image sensor: origins (n, 3), unit directions (n, 3)."""
    M = as_matrix(X_WV)
    tx, ty = camera.tan_half_fov
    d_C = np.column_stack([rng.uniform(-tx, tx, n), rng.uniform(-ty, ty, n), np.ones(n)])
    d_W = d_C @ M[:3, :3].T
    d_W /= np.linalg.norm(d_W, axis=1, keepdims=True)
    return np.broadcast_to(M[:3, 3], (n, 3)).copy(), d_W


def sample_seen_surface(scene, camera: Camera, X_WV, m: int, rng: np.random.Generator, *, box=None,
                        max_rays_factor: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """m (points, normals) that the virtual camera sees (inside `box` if given); normals face the camera."""
    near, far = camera.range
    points, normals, cast = [], [], 0
    got = 0
    while got < m:
        if cast >= max_rays_factor * m:
            what = "inside region.box" if box is not None else "within its range"
            raise RegionError(f"the virtual camera sees no surface {what} ({cast} rays cast, {got} hits)")
        batch = max(m, 1024)
        o, d = pixel_rays(camera, X_WV, batch, rng)
        cast += batch
        t, prim, ng = cast_rays(scene, o, d)
        p = o + t[:, None] * d
        depth = t * (d @ as_matrix(X_WV)[:3, 2])
        ok = (prim >= 0) & (depth >= near) & (depth <= far)
        if box is not None:
            ok &= in_box(p, box)
        n = ng[ok] / np.linalg.norm(ng[ok], axis=1, keepdims=True)
        n *= -np.sign(np.einsum("ij,ij->i", n, d[ok]))[:, None]  # towards the camera
        points.append(p[ok])
        normals.append(n)
        got += int(ok.sum())
    return np.vstack(points)[:m], np.vstack(normals)[:m]


def sample_surfaces_in_box(V: np.ndarray, F: np.ndarray, box, m: int, rng: np.random.Generator):
    """Beyond the paper: m points uniform by area over every triangle part inside the box, with normals."""
    tri = V[F]
    centroid_in = in_box(tri.mean(axis=1), box) | in_box(tri[:, 0], box) | in_box(tri[:, 1], box) | \
        in_box(tri[:, 2], box)
    tri = tri[centroid_in]
    if not len(tri):
        raise RegionError("region.box holds no surface")
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normals_t = cross / np.maximum(2 * area[:, None], 1e-12)
    points, normals, got = [], [], 0
    for _ in range(100):
        k = rng.choice(len(tri), size=2 * m, p=area / area.sum())
        r1, r2 = rng.random(2 * m), rng.random(2 * m)
        s = np.sqrt(r1)
        p = (1 - s)[:, None] * tri[k, 0] + (s * (1 - r2))[:, None] * tri[k, 1] + (s * r2)[:, None] * tri[k, 2]
        ok = in_box(p, box)
        points.append(p[ok])
        normals.append(normals_t[k[ok]])
        got += int(ok.sum())
        if got >= m:
            break
    if got == 0:
        raise RegionError("region.box holds no surface")
    return np.vstack(points)[:m], np.vstack(normals)[:m]


def region3d(scene, V, F, camera: Camera, X_WV, *, m: int, rng: np.random.Generator, density=None, box=None,
             all_surfaces: bool = False) -> Region:
    """The samples i_j of eq. (9) and the density each requires: uniform `density`, or the virtual camera's
    own (eq. 2 with s_i = s_v; samples it does not face or cannot resolve require nothing)."""
    if all_surfaces:
        points, normals = sample_surfaces_in_box(V, F, box, m, rng)
    else:
        points, normals = sample_seen_surface(scene, camera, X_WV, m, rng, box=box)
    if density is not None:
        required = uniform_required_density(len(points), density)
    else:
        required = pixel_density(camera, X_WV, points, normals)
    area = float("nan")
    return Region(points, normals, required, area=area)
