"""How good is a map: precision and recall of its occupied voxels against the true geometry's voxels."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .octomap_map import OccupancyMap
from .voxel_keys import contains, pack_keys, unpack_codes


def barycentric_grid(n: int) -> np.ndarray:
    """(m, 3) barycentric coordinates (i, j, n - i - j) / n of a triangle's regular grid, m = (n+1)(n+2)/2."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    i, j = i[keep], j[keep]
    return np.column_stack([i, j, n - i - j]) / n


def voxelise_triangles(V, F, resolution) -> np.ndarray:
    """(K, 3) int64 unique voxel keys floor(p / resolution) of every voxel the surface of triangles (V (P, 3),
    F (Q, 3)) passes through.

    Each triangle is sampled on a regular barycentric grid whose spacing along every edge is at most
    resolution / 3 (vertices included), so no voxel the surface crosses by more than a sliver is missed.
    """
    V, F = np.asarray(V, float), np.asarray(F, np.int64)
    if len(F) == 0:
        return np.zeros((0, 3), np.int64)
    T = V[F]  # (Q, 3 corners, 3)
    edge = np.max(np.linalg.norm(T - np.roll(T, 1, axis=1), axis=2), axis=1)
    n = np.maximum(1, np.ceil(edge / (resolution / 3.0))).astype(np.int64)
    codes = []
    for m in np.unique(n):
        B = barycentric_grid(int(m))
        Tm = T[n == m]
        # Triangles with the same grid size in batches of ~2M points, to bound memory.
        per = max(1, 2_000_000 // len(B))
        for s in range(0, len(Tm), per):
            p = np.einsum("mc,qcx->qmx", B, Tm[s:s + per]).reshape(-1, 3)
            codes.append(np.unique(pack_keys(np.floor(p / resolution))))
    return unpack_codes(np.unique(np.concatenate(codes)))


def _in_box(keys: np.ndarray, resolution: float, box) -> np.ndarray:
    """(N,) bool: voxel centres inside box = [xmin, ymin, zmin, xmax, ymax, zmax] (all True for box=None)."""
    if box is None:
        return np.ones(len(keys), bool)
    c = (keys + 0.5) * resolution
    lo, hi = np.asarray(box[:3], float), np.asarray(box[3:], float)
    return np.all((c >= lo) & (c <= hi), axis=1)


def _near(query: np.ndarray, reference: np.ndarray, tolerance_voxels: int) -> np.ndarray:
    """(N,) bool: a reference key lies within Chebyshev distance `tolerance_voxels` of each query key."""
    if len(reference) == 0 or len(query) == 0:
        return np.zeros(len(query), bool)
    d, _ = cKDTree(reference).query(query, k=1, p=np.inf, distance_upper_bound=tolerance_voxels + 0.5)
    return np.isfinite(d)


def _observed(keys: np.ndarray, known_codes: np.ndarray, tolerance_voxels: int) -> np.ndarray:
    """(N,) bool: the map knows (free or occupied) some voxel within Chebyshev `tolerance_voxels` of each key."""
    r = np.arange(-tolerance_voxels, tolerance_voxels + 1)
    offsets = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    seen = np.zeros(len(keys), bool)
    for o in offsets:  # (2t+1)^3 sorted-array lookups: no tree over the (many) free voxels
        seen |= contains(known_codes, pack_keys(keys + o))
    return seen


def map_quality(occ_map: OccupancyMap, V_true, F_true, *, box=None, tolerance_voxels=1) -> dict:
    """Precision and recall of the map's occupied voxels against the voxelised true triangles, at the map's
    resolution, in the region the map has observed.

    - A true surface voxel (`voxelise_triangles`) counts for recall only if it has been observed: the map has a
      known (free or occupied) voxel within `tolerance_voxels` of it (Chebyshev distance in keys). It is found
      if an occupied map voxel lies within `tolerance_voxels` of it.
    - An occupied map voxel is a true positive if a true surface voxel lies within `tolerance_voxels` of it.
    The tolerance is there because depth noise and a surface lying on a voxel boundary move the occupied voxel
    by ±1 voxel at 0.1 m; tolerance_voxels=0 asks for the exact voxel.
    `box=[xmin, ymin, zmin, xmax, ymax, zmax]` (m) keeps only voxels whose centres lie inside, in both sets.
    Returns {"precision", "recall", "map_occupied", "true_observed", "resolution"} (nan for an empty set).
    """
    res = occ_map.resolution
    occupied = occ_map.occupied_keys()
    occupied = occupied[_in_box(occupied, res, box)]
    true = voxelise_triangles(V_true, F_true, res)
    true = true[_in_box(true, res, box)]
    true = true[_observed(true, occ_map.known_codes(), tolerance_voxels)]
    tp = _near(occupied, true, tolerance_voxels).sum()
    found = _near(true, occupied, tolerance_voxels).sum()
    return {"precision": float(tp / len(occupied)) if len(occupied) else float("nan"),
            "recall": float(found / len(true)) if len(true) else float("nan"),
            "map_occupied": int(len(occupied)), "true_observed": int(len(true)), "resolution": res}
