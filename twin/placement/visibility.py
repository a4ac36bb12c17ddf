"""The visibility term v(s, p) of eq. (2) for every sample at once, over the scene's geometry.

Two backends over the same triangles / the same SceneGraph:
- `EmbreeVisibility`: an occlusion ray from the camera to each sample (Intel Embree through embreex).
- `DepthImageVisibility` (reference): Drake's RenderDepthImage from the camera pose, used as a per-pixel ray cast;
  a sample is visible when it is not farther than the rendered depth at its pixel (a shadow-map test).
"""
from __future__ import annotations

import numpy as np

from .camera import Camera, as_matrix

# Samples are lifted off their surface by this much (m) before a ray is cast, so they do not occlude themselves.
SURFACE_OFFSET = 2e-3


def ray_scene(V: np.ndarray, F: np.ndarray):
    """An Embree scene of the triangles (V, F)."""
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh
    scene = rtcs.EmbreeScene()
    if len(F):
        TriangleMesh(scene, np.ascontiguousarray(V, np.float32), np.ascontiguousarray(F, np.int32))
    return scene


def cast_rays(scene, origins: np.ndarray, directions: np.ndarray):
    """First hits of rays: (t (N,), triangle index (N,), -1 on a miss, geometric normal (N, 3))."""
    out = scene.run(np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32),
                    query="INTERSECT", output=1)
    return np.asarray(out["tfar"], float), np.asarray(out["primID"]), np.asarray(out["Ng"], float)


class EmbreeVisibility:
    """v(s, p) by occlusion rays from the camera centre to each sample (lifted along its normal by `offset`: on a
    voxel map about a voxel, so the map's staircase does not hide its samples); `where` spares the rays to
    samples whose density is 0 anyway."""

    def __init__(self, V: np.ndarray, F: np.ndarray, points_W: np.ndarray, normals_W: np.ndarray, *,
                 offset: float = SURFACE_OFFSET, scene=None):
        self.scene = ray_scene(V, F) if scene is None else scene  # `scene`: (V, F)'s, if already built
        self.targets = (points_W + offset * normals_W).astype(np.float32)

    def __call__(self, camera: Camera, X_WC, where: np.ndarray | None = None) -> np.ndarray:
        """(m,) bool, or (len(where),) bool for the samples `where` (indices)."""
        targets = self.targets if where is None else self.targets[where]
        return self.seen_from(as_matrix(X_WC)[:3, 3][None], targets, [len(targets)])

    def seen_many(self, p_WC: np.ndarray, where: list[np.ndarray]) -> np.ndarray:
        """Eq. (2)'s v for K cameras at once (one Embree call): camera k at p_WC[k] (K, 3) to the samples
        where[k]; returns the concatenated bools, len(where[0]) + ... + len(where[K-1])."""
        if not where:
            return np.zeros(0, bool)
        return self.seen_from(p_WC, self.targets[np.concatenate(where)], [len(w) for w in where])

    def seen_from(self, p_WC: np.ndarray, targets: np.ndarray, counts: list[int]) -> np.ndarray:
        """Occlusion rays from p_WC[k] to the next counts[k] targets; True where nothing is in between."""
        origins = np.repeat(np.asarray(p_WC, np.float32), counts, axis=0)
        if not len(origins):
            return np.zeros(0, bool)
        occluded = self.scene.run(origins, np.ascontiguousarray(targets - origins),
                                  dists=np.ones(len(origins), np.float32), query="OCCLUDED")
        return np.asarray(occluded) == -1


class DepthImageVisibility:
    """Reference backend: `render_depth(camera, X_WC) -> (depth (H, W), fx, fy, cx, cy)`, e.g. Drake's
    QueryObject.RenderDepthImage; a sample is seen if its depth along the optical axis is within `tolerance`
    (m, plus 1 % of the depth) of the rendered depth at its pixel."""

    def __init__(self, render_depth, points_W: np.ndarray, normals_W: np.ndarray, *, tolerance: float = 0.02):
        self.render_depth = render_depth
        self.points_W = points_W + SURFACE_OFFSET * normals_W
        self.tolerance = tolerance

    def __call__(self, camera: Camera, X_WC, where: np.ndarray | None = None) -> np.ndarray:
        """(m,) bool, or (len(where),) bool for the samples `where` (indices)."""
        M = as_matrix(X_WC)
        depth, fx, fy, cx, cy = self.render_depth(camera, M)
        p_C = (self.points_W - M[:3, 3]) @ M[:3, :3]
        z = p_C[:, 2]
        h, w = depth.shape
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.floor(fx * p_C[:, 0] / z + cx + 0.5).astype(np.int64, copy=False)
            v = np.floor(fy * p_C[:, 1] / z + cy + 0.5).astype(np.int64, copy=False)
        inside = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        seen = np.zeros(len(z), bool)
        d = depth[v[inside], u[inside]]
        # inf = nothing hit up to the far plane: nothing stands in front; 0 = an occluder nearer than the range
        free = ~np.isfinite(d)
        seen[inside] = free | ((d > 0) & (z[inside] <= d + self.tolerance + 0.01 * z[inside]))
        return seen if where is None else seen[where]
