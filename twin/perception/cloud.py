"""Depth image -> camera-frame points -> world-frame points -> one point per voxel.

Pinhole back-projection in Drake's camera frame C (+z forward, +x right, +y down); pixel (u, v) = (column, row)
has its centre at image coordinates (u, v), so a point p_CP projects to u = fx x / z + cx, v = fy y / z + cy.
Drake's depth is the z coordinate (along the optical axis), not the length of the ray.
"""
from __future__ import annotations

import numpy as np

from ..placement.camera import as_matrix
from .noise import clip_to_range, kinect_depth_noise


def depth_to_points_C(depth, fx, fy, cx, cy, *, stride=1) -> np.ndarray:
    """Back-projection p_CP = (z (u - cx) / fx, z (v - cy) / fy, z) of every `stride`-th pixel (rows and columns)
    whose depth z is finite and > 0. depth (H, W) in metres -> p_CP (N, 3)."""
    depth = np.asarray(depth)
    z = depth[::stride, ::stride].astype(float)
    v, u = np.mgrid[0:depth.shape[0]:stride, 0:depth.shape[1]:stride]
    ok = np.isfinite(z) & (z > 0)
    z = z[ok]
    return np.column_stack([z * (u[ok] - cx) / fx, z * (v[ok] - cy) / fy, z])


def points_to_world(p_CP, X_WC) -> np.ndarray:
    """p_WP = X_WC p_CP for p_CP (N, 3); X_WC a 4x4 matrix or RigidTransform."""
    X = as_matrix(X_WC)
    return np.asarray(p_CP, float) @ X[:3, :3].T + X[:3, 3]


def voxel_downsample(p_WP, voxel) -> np.ndarray:
    """The centroid of the points in each occupied cube of a grid of edge `voxel` (cells floor(p / voxel)).
    (N, 3) -> (M, 3), M = number of distinct cells, rows in the order of their cells' keys."""
    p = np.asarray(p_WP, float)
    if len(p) == 0:
        return p.reshape(0, 3)
    k = np.floor(p / voxel).astype(np.int64)
    k -= k.min(axis=0)
    dims = k.max(axis=0) + 1
    code = np.ravel_multi_index(k.T, dims)  # one integer per cell: faster than np.unique(axis=0)
    _, cell, count = np.unique(code, return_inverse=True, return_counts=True)
    sums = np.stack([np.bincount(cell, weights=p[:, i], minlength=len(count)) for i in range(3)], axis=1)
    return sums / count[:, None]


def depth_image_to_cloud_W(depth, fx, fy, cx, cy, X_WC, *, stride=4, voxel=0.05, rng=None,
                           range_m=None) -> np.ndarray:
    """World-frame cloud of a depth image (H, W) taken at X_WC: every `stride`-th pixel, back-projected, moved
    to W and reduced to one point per `voxel` cube (voxel=None or 0: no reduction). -> (M, 3).

    `rng` (np.random.Generator): Kinect noise (`kinect_depth_noise`) on the sampled pixels only (independent per
    pixel, so the same as noising the whole image first, ~50x cheaper at stride 4). `range_m=(near, far)`: the
    sensor's range, applied after the noise (`clip_to_range`). The sub-image of every stride-th pixel is a
    camera of intrinsics (fx, fy, cx, cy) / stride: pixel u = stride i has x = z (i - cx/stride) / (fx/stride).
    """
    sub = np.asarray(depth)[::stride, ::stride]
    if rng is not None:
        sub = kinect_depth_noise(sub, rng)
    if range_m is not None:
        sub = clip_to_range(sub, range_m)
    p_CP = depth_to_points_C(sub, fx / stride, fy / stride, cx / stride, cy / stride)
    p_WP = points_to_world(p_CP, X_WC)
    return voxel_downsample(p_WP, voxel) if voxel else p_WP
