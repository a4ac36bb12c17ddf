"""The robots' map of the unknown environment: an OctoMap (Hornung et al. 2013, the paper's [11]) via octomap-python.

Voxel keys are integers k = floor(p_W / resolution) (per axis), the voxel of key k spans [k, k+1) * resolution and
its centre is (k + 0.5) * resolution; this is OctoMap's own key minus 2^15. OctoMap prunes eight equal children
into one bigger leaf; everything here that returns voxels expands such leaves back to `resolution`.

Beside the tree, the map keeps the first and second moments of the beam end points that fell in each voxel
(OctoMap keeps occupancy only): their mean, and their covariance, whose flattest axis is the surface's normal
there and whose spread is how much of the voxel the surface fills. A true surface can lie anywhere inside its
voxel, half a voxel behind the voxel's exposed face on average; `surface_points` moves points of the exposed
faces onto the plane those end points show, `surface_support` tells whether a face point lies where end points
fell at all (a voxel a surface only grazes has exposed faces well beyond the surface), and `surface_normals`
takes a voxel's own plane before a neighbourhood's.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import octomap
from scipy.spatial import cKDTree

# Integer keys are packed into one int64 (21 bits per axis, offset to be non-negative) for sorted-array lookups.
_BITS = 21
_OFFSET = 1 << (_BITS - 1)

# The upper triangle of a 3 x 3 product, in the order the moments are kept (xx, xy, xz, yy, yz, zz).
_MOMENT_I = np.array([0, 0, 0, 1, 1, 2])
_MOMENT_J = np.array([0, 1, 2, 1, 2, 2])

# The six face directions of a voxel.
_DIRECTIONS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.int64)

# PCA normals: neighbours within this many voxels; lattice points in a ball of radius 2.5 number 81.
NORMAL_RADIUS_VOXELS = 2.5
_NORMAL_K = 81
_NORMAL_MIN_NEIGHBOURS = 6

# A voxel's end points show a plane when there are enough of them, spread over the voxel in two directions and
# flat in the third: 10 points at least, second axis std >= 0.1 voxel, flattest std <= 0.3 x the second's.
PLANE_MIN_HITS = 10
_PLANE_MIN_SPREAD = 0.1
_PLANE_MAX_FLATNESS = 0.3
# A uniform spread over a width w has std w / sqrt(12): the end points reach sqrt(3) std either side of the mean.
_SUPPORT_STDS = np.sqrt(3.0)
# A voxel's plane is the surface of one of its exposed faces when within 72 deg of the face normal: a staircase of
# voxels on a wall at 60 deg shows faces at 60 deg, a column's edge voxel (end points on the other face) at 90.
_FACE_PLANE_MIN_COS = 0.3


def pack_keys(k) -> np.ndarray:
    """(N, 3) int voxel keys -> (N,) int64 codes, unique per key, for |k| < 2^20."""
    k = np.asarray(k, np.int64) + _OFFSET
    return (k[:, 0] << (2 * _BITS)) | (k[:, 1] << _BITS) | k[:, 2]


def unpack_codes(codes) -> np.ndarray:
    """Inverse of `pack_keys`: (N,) int64 codes -> (N, 3) int64 keys."""
    codes = np.asarray(codes, np.int64)
    mask = (1 << _BITS) - 1
    return np.column_stack([codes >> (2 * _BITS), (codes >> _BITS) & mask, codes & mask]) - _OFFSET


def contains(sorted_codes: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """(N,) bool: which of `codes` occur in the sorted array `sorted_codes`."""
    if len(sorted_codes) == 0:
        return np.zeros(len(codes), bool)
    i = np.minimum(np.searchsorted(sorted_codes, codes), len(sorted_codes) - 1)
    return sorted_codes[i] == codes


class OccupancyMap:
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

    # -- updates ---------------------------------------------------------------------------------------------
    def insert_cloud(self, p_WP, p_WS, *, discretize=False) -> None:
        """Insert the end points p_WP (N, 3) of beams from the sensor origin p_WS (3,): octomap's
        insertPointCloud (one update per voxel and scan, occupied wins over free). `discretize=True` casts one
        ray per end-point voxel instead of per point (faster, end points snapped to voxel centres)."""
        p = np.ascontiguousarray(np.asarray(p_WP, float).reshape(-1, 3))
        if len(p):
            origin = np.ascontiguousarray(p_WS, float).reshape(3)
            self.tree.insertPointCloud(p, origin, maxrange=self.max_range, discretize=bool(discretize))
            self._add_hits(p[np.linalg.norm(p - origin, axis=1) <= self.max_range])  # octomap drops the rest
        self.revision += 1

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

    def _face_keys(self, p_W, n_face_W) -> np.ndarray:
        """The occupied voxel behind each exposed-face point p_W (N, 3) of outward normal n_face_W (N, 3)."""
        return np.floor((p_W - 0.5 * self.resolution * n_face_W) / self.resolution).astype(np.int64)

    # -- voxel sets ------------------------------------------------------------------------------------------
    def _voxels(self) -> dict:
        """{'occupied': keys (K, 3), 'free': keys (L, 3)} at `resolution`, pruned leaves expanded."""
        if self._cache_revision != self.revision:
            self._cache = {}
            self._cache_revision = self.revision
        if "occupied" not in self._cache:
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
            for name, sel in (("occupied", flags), ("free", ~flags)):  # sorted: the same set, the same array
                self._cache[name] = keys[sel][np.argsort(pack_keys(keys[sel]), kind="stable")]
        return self._cache

    def _cached(self, name, make):
        self._voxels()
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    def occupied_keys(self) -> np.ndarray:
        """(K, 3) int64 keys of the occupied voxels at `resolution`, sorted (x, then y, then z)."""
        return self._voxels()["occupied"]

    def free_keys(self) -> np.ndarray:
        """(L, 3) int64 keys of the free voxels at `resolution`, sorted."""
        return self._voxels()["free"]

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

    # -- geometry for ray casting ---------------------------------------------------------------------------
    def surface_triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """The faces of occupied voxels that do not touch another occupied voxel, as triangles: V (P, 3) float
        vertices (shared between faces), F (Q, 3) int32, two per face, counter-clockwise seen from outside (the
        geometric normal points out of the voxel). Empty map: (0, 3) and (0, 3)."""
        def make():
            k = self.occupied_keys()
            codes = np.sort(pack_keys(k))
            corners = []
            for d in _DIRECTIONS:
                exposed = k[~contains(codes, pack_keys(k + d))]
                a = int(np.flatnonzero(d)[0])
                b, c = (a + 1) % 3, (a + 2) % 3
                # Corners (0,0) (1,0) (1,1) (0,1) in (b, c): counter-clockwise about +a, as e_b x e_c = e_a.
                quad = np.zeros((4, 3), np.int64)
                quad[:, a] = 1 if d[a] > 0 else 0
                quad[:, b] = [0, 1, 1, 0]
                quad[:, c] = [0, 0, 1, 1]
                if d[a] < 0:
                    quad = quad[::-1]
                corners.append(exposed[:, None, :] + quad[None])
            lattice = np.concatenate(corners).reshape(-1, 3)  # 4 integer lattice corners per face
            if len(lattice) == 0:
                return np.zeros((0, 3)), np.zeros((0, 3), np.int32)
            unique, index = np.unique(pack_keys(lattice), return_inverse=True)
            first = np.zeros(len(unique), np.int64)
            first[index] = np.arange(len(index))
            V = lattice[first] * self.resolution
            quads = index.reshape(-1, 4).astype(np.int32)
            F = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
            return V, F
        return self._cached("surface", make)

    def surface_points(self, p_W, n_face_W, *, index=None) -> np.ndarray:
        """Points p_W (N, 3) on exposed voxel faces of outward normal n_face_W (N, 3, axis-aligned), moved onto
        the surface the end points show, by at most one voxel: onto the plane of the voxel's end points (the
        nearest point) where they show one within 72 deg of the face normal, else along -n_face_W onto the
        plane through their mean normal to the face, at most one voxel deep. Points whose voxel has no end
        points (a map read from a .bt file without its hits) stay on the face. `index`: the faces' voxels as
        `_hit_index` gives them, if already looked up."""
        p = np.asarray(p_W, float).reshape(-1, 3)
        n = np.asarray(n_face_W, float).reshape(-1, 3)
        i, found = index if index is not None else self._hit_index(self._face_keys(p, n))
        move = np.zeros_like(p)
        if found.any():
            pl = self._planes()
            f = np.flatnonzero(found)
            offset = p[f] - pl["mean"][i[f]]
            depth = np.clip(np.einsum("ij,ij->i", offset, n[f]), 0.0, self.resolution)
            move[f] = depth[:, None] * n[f]
            n_v, usable = self._face_planes(i[f], found[f], n[f])
            dist = np.clip(np.einsum("ij,ij->i", offset[usable], n_v[usable]), -self.resolution, self.resolution)
            move[f[usable]] = dist[:, None] * n_v[usable]
        return p - move

    def surface_support(self, p_W, n_face_W, *, tolerance: float | None = None, index=None) -> np.ndarray:
        """Whether each point p_W (N, 3) of an exposed face (outward normal n_face_W) lies within the spread of
        its voxel's end points across the face (N,): within sqrt(3) std of their mean along both face axes, plus
        `tolerance` (default a tenth of a voxel). A voxel a surface only grazes (a column's edge 2 cm into it)
        is occupied and shows a full face, most of it beside the surface. Voxels with fewer than
        PLANE_MIN_HITS end points, or without moments (an old hits file or none), give True. `index` as in
        `surface_points`."""
        p = np.asarray(p_W, float).reshape(-1, 3)
        n = np.asarray(n_face_W, float).reshape(-1, 3)
        tol = 0.1 * self.resolution if tolerance is None else float(tolerance)
        i, found = index if index is not None else self._hit_index(self._face_keys(p, n))
        out = np.ones(len(p), bool)
        if not found.any() or not self._hit_moments.any():
            return out
        pl = self._planes()
        f = np.flatnonzero(found & (self._hit_counts[i] >= PLANE_MIN_HITS))
        if not len(f):
            return out
        cov = pl["cov"][i[f]]
        offset = p[f] - pl["mean"][i[f]]
        axis = np.argmax(np.abs(n[f]), axis=1)
        ok = np.ones(len(f), bool)
        for k in (1, 2):  # the two axes along the face
            a = (axis + k) % 3
            std = np.sqrt(np.maximum(cov[np.arange(len(f)), a, a], 0.0))
            ok &= np.abs(offset[np.arange(len(f)), a]) <= _SUPPORT_STDS * std + tol
        out[f] = ok
        return out

    def _occupied_kdtree(self) -> cKDTree:
        return self._cached("kdtree", lambda: cKDTree(self.occupied_centers()))

    def surface_normals(self, p_W, toward_W, *, chunk=20000) -> np.ndarray:
        """Unit normals (N, 3) at points p_W (N, 3) on the mapped surface, facing `toward_W` (3,), from the voxel
        centres around them (`surface_samples` prefers the end points' planes).

        The normal is the eigenvector of the smallest eigenvalue of the covariance (PCA) of the occupied voxel
        centres within 2.5 voxels of the point. With fewer than 6 such centres, or centres along a line (second
        eigenvalue ~ 0), it is the axis-aligned face normal: the dominant axis of the offset from the nearest
        occupied centre to the point (or to `toward_W` when the point is that centre).
        """
        p = np.asarray(p_W, float).reshape(-1, 3)
        toward = np.asarray(toward_W, float).reshape(3)
        centres = self.occupied_centers()
        if len(p) == 0:
            return np.zeros((0, 3))
        if len(centres) == 0:
            return _facing(_axis_normal(toward - p), p, toward)
        tree = self._occupied_kdtree()
        padded = np.vstack([centres, np.zeros((1, 3))])  # index len(centres) = no neighbour
        out = np.empty_like(p)
        for s in range(0, len(p), chunk):
            q = p[s:s + chunk]
            dist, idx = tree.query(q, k=min(_NORMAL_K, len(centres)),
                                   distance_upper_bound=NORMAL_RADIUS_VOXELS * self.resolution * (1 + 1e-9))
            dist, idx = dist.reshape(len(q), -1), idx.reshape(len(q), -1)
            w = np.isfinite(dist)
            count = w.sum(axis=1)
            P = padded[idx]
            mean = (P * w[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
            D = (P - mean[:, None, :]) * w[..., None]
            cov = np.einsum("nki,nkj->nij", D, D) / np.maximum(count, 1)[:, None, None]
            lam, vec = np.linalg.eigh(cov)
            n = vec[:, :, 0]
            poor = (count < _NORMAL_MIN_NEIGHBOURS) | (lam[:, 1] < 0.05 * self.resolution**2)
            if poor.any():
                nearest = padded[idx[poor, 0]]
                offset = q[poor] - nearest
                at_centre = (np.linalg.norm(offset, axis=1) < 1e-9) | (count[poor] == 0)
                offset[at_centre] = toward - q[poor][at_centre]
                n[poor] = _axis_normal(offset)
            out[s:s + chunk] = _facing(n, q, toward)
        return out

    def surface_samples(self, face_W, n_face_W, toward_W) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Region samples from points face_W (N, 3) on exposed voxel faces of outward normal n_face_W (N, 3),
        seen from toward_W (3,): (p_W (N, 3) on the surface (`surface_points`), unit normals n_W (N, 3) facing
        toward_W, supported (N,) (`surface_support`)).

        The normal is the plane of the face's own voxel's end points; where the voxel shows no plane, or one
        edge-on to the face (a column's edge voxel, whose end points lie mostly on the other face), the mean of
        the planes of the voxels within 1.5 voxels that face the same way (within 72 deg of the face normal),
        and the point moves along the face normal onto that mean plane; failing both, `surface_normals` of the
        voxel centres."""
        f = np.asarray(face_W, float).reshape(-1, 3)
        n_face = np.asarray(n_face_W, float).reshape(-1, 3)
        toward = np.asarray(toward_W, float).reshape(3)
        index = self._hit_index(self._face_keys(f, n_face))  # each face's voxel, looked up once
        supported = self.surface_support(f, n_face, index=index)
        p = self.surface_points(f, n_face, index=index)
        if not self._hit_moments.any():  # no planes kept (an old hits file, or none)
            return p, self.surface_normals(p, toward), supported
        n = np.zeros_like(p)
        n_own, own = self._face_planes(*index, n_face)
        n[own] = n_own[own]
        rest = np.flatnonzero(~own)
        pl = self._planes()
        flat = np.flatnonzero(pl["planar"])
        if len(rest) and len(flat):
            tree = self._cached("plane_tree", lambda: cKDTree(pl["mean"][flat]))
            normals = pl["vec"][flat, :, 0]
            for j, near in zip(rest, tree.query_ball_point(f[rest], 1.5 * self.resolution)):
                if not near:
                    continue
                m = normals[near] * np.sign(normals[near] @ n_face[j])[:, None]  # outward, as the face
                same = m @ n_face[j] >= _FACE_PLANE_MIN_COS
                if not same.any():
                    continue
                v = m[same].sum(axis=0)
                n[j] = v / np.linalg.norm(v)
                # and the point: along the face normal onto that plane (through those voxels' mean end points)
                c = pl["mean"][flat[np.asarray(near)[same]]].mean(axis=0)
                depth = (f[j] - c) @ n[j] / max(n[j] @ n_face[j], 1e-9)
                p[j] = f[j] - np.clip(depth, 0.0, self.resolution) * n_face[j]
        left = np.flatnonzero(~n.any(axis=1))  # no plane of its own nor of its neighbours: the voxel centres'
        if len(left):
            n[left] = self.surface_normals(p[left], toward)
        return p, _facing(n, p, toward), supported

    def _face_planes(self, i, found, n_face_W):
        """(normal (N, 3), usable (N,)) of the end points' plane of hit voxels `i` (`_hit_index`, with `found`)
        behind face points of outward normal n_face_W (N, 3): usable where the voxel shows a plane within 72 deg
        of the face normal (not a column's edge voxel, whose end points lie mostly on the other face)."""
        pl = self._planes()
        n_v = np.where(found[:, None], pl["vec"][i, :, 0], 0.0)
        usable = found & pl["planar"][i] & (np.abs(np.einsum("ij,ij->i", n_v, n_face_W)) >= _FACE_PLANE_MIN_COS)
        return n_v, usable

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


def _axis_normal(d: np.ndarray) -> np.ndarray:
    """(N, 3) unit axis vectors along the dominant component of each d (N, 3), with its sign."""
    d = np.atleast_2d(d)
    n = np.zeros_like(d, dtype=float)
    a = np.argmax(np.abs(d), axis=1)
    n[np.arange(len(d)), a] = np.where(d[np.arange(len(d)), a] < 0, -1.0, 1.0)
    return n


def _facing(n_W: np.ndarray, p_W: np.ndarray, toward_W: np.ndarray) -> np.ndarray:
    """Normals n_W (N, 3) flipped where they point away from toward_W as seen from p_W (N, 3)."""
    flip = np.einsum("ij,ij->i", n_W, toward_W - p_W) < 0
    return np.where(flip[:, None], -n_W, n_W)
