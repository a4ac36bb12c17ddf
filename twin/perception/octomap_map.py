"""The robots' map of the unknown environment: an OctoMap (Hornung et al. 2013, the paper's [11]) via octomap-python.

Voxel keys are those of `voxel_keys` (k = floor(p_W / resolution) per axis). OctoMap prunes eight equal children
into one bigger leaf; everything here that returns voxels expands such leaves back to `resolution`.

Only a hit makes a voxel occupied (a miss lowers its log-odds; a pruned leaf's children were all updated), so the
occupied voxels are found among those that ever held a beam's end point (`_candidate_codes`), asked of the tree in one
`getLabels` call, rather than by walking every leaf in Python at each capture (a third of the building's loop).

Beside the tree, the map keeps the first and second moments of the beam end points that fell in each voxel
(OctoMap keeps occupancy only): their mean, and their covariance, whose flattest axis is the surface's normal
there and whose spread is how much of the voxel the surface fills. What is made of them as geometry (exposed
faces, surface points, support and normals) is `map_surface`'s `MapSurface`, mixed into `OccupancyMap`.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import octomap

from .map_surface import PLANE_MIN_HITS, MapSurface, _PLANE_MAX_FLATNESS, _PLANE_MIN_SPREAD
from .voxel_keys import pack_keys, unpack_codes

# The upper triangle of a 3 x 3 product, in the order the moments are kept (xx, xy, xz, yy, yz, zz).
_MOMENT_I = np.array([0, 0, 0, 1, 1, 2])
_MOMENT_J = np.array([0, 1, 2, 1, 2, 2])


class OccupancyMap(MapSurface):
    """An `octomap.OcTree` of edge `resolution` (m), filled by ray insertion of point clouds (free space along
    each beam up to `max_range` m, occupied at its end point). `revision` counts the inserts; the voxel sets
    derived from the tree are cached per revision."""

    def __init__(self, resolution=0.1, *, max_range=5.0):
        self.resolution = float(resolution)
        self.max_range = float(max_range)
        self.revision = 0
        self.tree = octomap.OcTree(self.resolution)
        self._cache = {}
        self._cache_revision = -1
        # end points per voxel: sorted packed codes, their coordinate sums (K, 3), the sums of the products of
        # their coordinates relative to the voxel's corner (K, 6: xx, xy, xz, yy, yz, zz) and counts (K,)
        self._hit_codes = np.zeros(0, np.int64)
        self._hit_sums = np.zeros((0, 3))
        self._hit_moments = np.zeros((0, 6))
        self._hit_counts = np.zeros(0, np.int64)
        self._hit_pending: list[np.ndarray] = []  # end points not merged yet (merged when the means are read)
        self._hit_planes = None  # per-voxel planes of the merged end points (`_planes`)
        # sorted codes of every voxel that may be occupied (ever hit, or marked), and codes not merged yet
        self._candidate_codes = np.zeros(0, np.int64)
        self._candidate_pending: list[np.ndarray] = []

    # -- updates ---------------------------------------------------------------------------------------------
    def insert_cloud(self, p_WP, p_WS, *, discretize=False) -> None:
        """Insert the end points p_WP (N, 3) of beams from the sensor origin p_WS (3,): octomap's
        insertPointCloud (one update per voxel and scan, occupied wins over free). `discretize=True` casts one
        ray per end-point voxel instead of per point (faster, end points snapped to voxel centres)."""
        p = np.ascontiguousarray(np.asarray(p_WP, float).reshape(-1, 3))
        if len(p):
            origin = np.ascontiguousarray(p_WS, float).reshape(3)
            self.tree.insertPointCloud(p, origin, maxrange=self.max_range, discretize=bool(discretize))
            rng = np.linalg.norm(p - origin, axis=1)
            self._add_hits(p[rng <= self.max_range])  # octomap drops the rest
            # octomap's own keys (float32 points), with a margin on its float range test: a superset is safe
            self._add_candidates(p[rng <= self.max_range * (1 + 1e-6) + 1e-6])
        self.revision += 1

    def update_voxels(self, p_W, occupied: bool) -> None:
        """One log-odds update (octomap's updateNode) of the voxels holding the points p_W (N, 3): a hit where
        `occupied`, else a miss. For maps made without beams (tests, edits)."""
        p = np.ascontiguousarray(np.asarray(p_W, float).reshape(-1, 3))
        self.tree.updateNodes(list(p), bool(occupied))
        if occupied:
            self._add_candidates(p)
        self.revision += 1

    def _add_candidates(self, p_W: np.ndarray) -> None:
        """The voxels octomap puts the points p_W in: floor(p / resolution) on the points as float32, octomap's
        point3d (numpy's double keys differ for points within float32's rounding of a voxel's face)."""
        if len(p_W):
            keys = np.floor(p_W.astype(np.float32).astype(float) * (1.0 / self.resolution)).astype(np.int64)
            self._candidate_pending.append(pack_keys(keys))

    def _add_hits(self, p_W: np.ndarray) -> None:
        """Keep end points for the per-voxel sums; they are merged when the means are next read, not at every
        insert (a capture inserts one cloud per robot, the means are read once per map revision CC uses)."""
        if len(p_W):
            self._hit_pending.append(p_W)

    def _merge_hits(self) -> None:
        """The pending end points into the sorted per-voxel sums (one merge for all of them)."""
        if not self._hit_pending:
            return
        p_W = np.concatenate(self._hit_pending)
        self._hit_pending = []
        keys = np.floor(p_W / self.resolution).astype(np.int64)
        local = p_W - keys * self.resolution  # small numbers: the covariance does not cancel digits away
        products = local[:, _MOMENT_I] * local[:, _MOMENT_J]
        codes = np.concatenate([self._hit_codes, pack_keys(keys)])
        sums = np.concatenate([self._hit_sums, p_W])
        moments = np.concatenate([self._hit_moments, products])
        counts = np.concatenate([self._hit_counts, np.ones(len(p_W), np.int64)])
        unique, inverse = np.unique(codes, return_inverse=True)
        self._hit_sums = np.column_stack([np.bincount(inverse, sums[:, i], len(unique)) for i in range(3)])
        self._hit_moments = np.column_stack([np.bincount(inverse, moments[:, i], len(unique)) for i in range(6)])
        self._hit_counts = np.bincount(inverse, counts, len(unique)).astype(np.int64)
        self._hit_codes = unique
        self._hit_planes = None

    def hit_means(self, keys) -> tuple[np.ndarray, np.ndarray]:
        """Mean end point (N, 3) of the voxels `keys` (N, 3) and whether any end point fell in each (N,)."""
        i, found = self._hit_index(keys)
        means = np.full((len(found), 3), np.nan)
        if found.any():
            means[found] = self._hit_sums[i[found]] / self._hit_counts[i[found], None]
        return means, found

    def _planes(self) -> dict:
        """Per hit voxel (the order of `_hit_codes`): mean (K, 3), covariance (K, 3, 3), its eigenvalues (K, 3,
        ascending) and eigenvectors (K, 3, 3, columns), and whether the end points show a plane (K,)."""
        self._merge_hits()
        if self._hit_planes is None:
            n = np.maximum(self._hit_counts, 1)[:, None]
            mean_W = self._hit_sums / n
            corner = unpack_codes(self._hit_codes) * self.resolution
            mean_L = mean_W - corner
            second = self._hit_moments / n
            cov = np.empty((len(n), 3, 3))
            for c, (i, j) in enumerate(zip(_MOMENT_I, _MOMENT_J)):
                cov[:, i, j] = cov[:, j, i] = second[:, c] - mean_L[:, i] * mean_L[:, j]
            lam, vec = np.linalg.eigh(cov) if len(n) else (np.zeros((0, 3)), np.zeros((0, 3, 3)))
            lam = np.maximum(lam, 0.0)
            planar = ((self._hit_counts >= PLANE_MIN_HITS) & (lam[:, 1] >= (_PLANE_MIN_SPREAD * self.resolution) ** 2)
                      & (lam[:, 0] <= _PLANE_MAX_FLATNESS ** 2 * lam[:, 1]))
            if len(self._hit_moments) and not self._hit_moments.any():  # a hits file without moments
                planar[:] = False
            self._hit_planes = {"mean": mean_W, "cov": cov, "lam": lam, "vec": vec, "planar": planar}
        return self._hit_planes

    def _hit_index(self, keys) -> tuple[np.ndarray, np.ndarray]:
        """Index into the per-voxel hit arrays of voxels `keys` (N, 3), and whether each has end points."""
        self._merge_hits()
        codes = pack_keys(np.asarray(keys, np.int64).reshape(-1, 3))
        if not len(self._hit_codes):
            return np.zeros(len(codes), np.int64), np.zeros(len(codes), bool)
        i = np.minimum(np.searchsorted(self._hit_codes, codes), len(self._hit_codes) - 1)
        return i, self._hit_codes[i] == codes

    # -- voxel sets ------------------------------------------------------------------------------------------
    def _voxels(self) -> dict:
        """The per-revision cache, with 'occupied': keys (K, 3) at `resolution`, sorted (x, then y, then z): those
        of the candidates (`_candidate_codes`) that the tree calls occupied."""
        if self._cache_revision != self.revision:
            self._cache = {}
            self._cache_revision = self.revision
        if "occupied" not in self._cache:
            if self._candidate_pending:
                self._candidate_codes = np.unique(np.concatenate([self._candidate_codes, *self._candidate_pending]))
                self._candidate_pending = []
            keys = unpack_codes(self._candidate_codes)
            centres = np.ascontiguousarray((keys + 0.5) * self.resolution)
            self._cache["occupied"] = keys[np.asarray(self.tree.getLabels(centres)) == 1] if len(keys) else keys
        return self._cache

    def _leaves(self) -> tuple[np.ndarray, np.ndarray]:
        """Every leaf of the tree expanded to `resolution`: keys (K, 3) sorted, and whether each is occupied."""
        centres, sizes, occupied = [], [], []
        tree = self.tree
        for leaf in tree.begin_leafs():
            centres.append((leaf.getX(), leaf.getY(), leaf.getZ()))
            sizes.append(leaf.getSize())
            occupied.append(tree.isNodeOccupied(leaf))
        c = np.array(centres, float).reshape(-1, 3)
        n = np.rint(np.array(sizes, float) / self.resolution).astype(np.int64)  # leaf edge in voxels
        occupied = np.array(occupied, bool)
        # A leaf of n voxels per edge has its lower corner n/2 voxels below its centre.
        corner = np.rint(c / self.resolution - n[:, None] / 2.0).astype(np.int64)
        keys = [corner[n == 1]]
        flags = [occupied[n == 1]]
        for m in np.unique(n[n > 1]):
            sel = n == m
            grid = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
            keys.append((corner[sel][:, None, :] + grid[None]).reshape(-1, 3))
            flags.append(np.repeat(occupied[sel], len(grid)))
        keys, flags = np.concatenate(keys), np.concatenate(flags)
        order = np.argsort(pack_keys(keys), kind="stable")  # sorted: the same set, the same array
        return keys[order], flags[order]

    def _cached(self, name, make):
        self._voxels()
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    def occupied_keys(self) -> np.ndarray:
        """(K, 3) int64 keys of the occupied voxels at `resolution`, sorted (x, then y, then z)."""
        return self._voxels()["occupied"]

    def free_keys(self) -> np.ndarray:
        """(L, 3) int64 keys of the free voxels at `resolution`, sorted (every leaf read: not for each capture)."""
        def make():
            keys, occupied = self._leaves()
            return keys[~occupied]
        return self._cached("free", make)

    def occupied_centers(self) -> np.ndarray:
        """(K, 3) centres of the occupied voxels at `resolution` (m)."""
        return (self.occupied_keys() + 0.5) * self.resolution

    def free_centers(self) -> np.ndarray:
        """(L, 3) centres of the free voxels at `resolution` (m)."""
        return (self.free_keys() + 0.5) * self.resolution

    def known_codes(self) -> np.ndarray:
        """Sorted packed codes (see `pack_keys`) of every known (free or occupied) voxel."""
        return self._cached("known_codes", lambda: np.sort(pack_keys(np.concatenate(
            [self.occupied_keys(), self.free_keys()]))))

    def state(self, p_W) -> np.ndarray:
        """(N,) int per point p_W (N, 3): -1 unknown, 0 free, 1 occupied. octomap-python's getLabels does it:
        a search for the leaf holding each point (at whatever depth pruning left it), then isNodeOccupied."""
        p = np.ascontiguousarray(np.asarray(p_W, float).reshape(-1, 3))
        return np.asarray(self.tree.getLabels(p), np.int64)

    # -- files and numbers -----------------------------------------------------------------------------------
    def write(self, path) -> Path:
        """Write the map as an OctoMap binary file (.bt, maximum-likelihood occupancy; opens in octovis).

        octomap's writeBinary thresholds the tree it writes in place, so a copy is written (through the full
        .ot serialisation) and this map keeps its log-odds."""
        path = Path(path)
        copy = octomap.OcTree.read(self.tree.write())
        if not copy.writeBinary(os.fsencode(path)):
            raise OSError(f"could not write OctoMap file {path}")
        self._merge_hits()
        np.savez_compressed(hits_path(path), codes=self._hit_codes, sums=self._hit_sums, counts=self._hit_counts,
                            moments=self._hit_moments, resolution=self.resolution)
        return path

    @classmethod
    def read(cls, path, *, max_range=5.0) -> "OccupancyMap":
        """A map from an OctoMap binary file (.bt); its resolution comes from the file."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no OctoMap file {path}")
        tree = octomap.OcTree(0.1)
        if not tree.readBinary(os.fsencode(path)):
            raise ValueError(f"{path} is not an OctoMap binary (.bt) file")
        m = cls(tree.getResolution(), max_range=max_range)
        m.tree = tree
        hits = hits_path(path)
        if hits.is_file():  # written beside the .bt by `write`; a plain .bt (e.g. from octovis) has none
            with np.load(hits) as z:
                if abs(float(z["resolution"]) - m.resolution) > 1e-9:
                    raise ValueError(f"{hits}: resolution {float(z['resolution'])} differs from {path}'s")
                m._hit_codes, m._hit_sums, m._hit_counts = z["codes"], z["sums"], z["counts"]
                # hits files of session 3 have no moments: planes and support are then not judged
                m._hit_moments = z["moments"] if "moments" in z else np.zeros((len(m._hit_codes), 6))
        keys, occupied = m._leaves()  # the file's occupied voxels are the candidates (it may have no hits file)
        m._candidate_codes = pack_keys(keys[occupied])
        return m

    def stats(self) -> dict:
        """resolution (m), occupied and free voxel counts at that resolution, the tree's memory (bytes), leaf
        nodes, revision."""
        return {"resolution": self.resolution, "occupied_voxels": int(len(self.occupied_keys())),
                "free_voxels": int(len(self.free_keys())), "memory_bytes": int(self.tree.memoryUsage()),
                "leaf_nodes": int(self.tree.getNumLeafNodes()), "revision": self.revision}


def hits_path(path) -> Path:
    """Where the per-voxel end-point means of the map `path` (.bt) are kept: `map.bt` -> `map.hits.npz`."""
    path = Path(path)
    return path.with_name(path.stem + ".hits.npz")
