"""The map as geometry: its exposed voxel faces as triangles for ray casting, and region samples on the surface
the beam end points show (points, support, normals). `MapSurface` is mixed into `OccupancyMap`, so the map's own
bookkeeping (tree, end-point moments, voxel sets, files) reads apart from what is made of it.

A true surface can lie anywhere inside its voxel, half a voxel behind the voxel's exposed face on average;
`surface_points` moves points of the exposed faces onto the plane the end points show, `surface_support` tells
whether a face point lies where end points fell at all (a voxel a surface only grazes has exposed faces well
beyond the surface), and `surface_normals` takes a voxel's own plane before a neighbourhood's.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .voxel_keys import contains, pack_keys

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


class MapSurface:
    """The surface methods of `OccupancyMap`. They use its `resolution`, `occupied_keys`, `occupied_centers`,
    `_cached` (per-revision cache), `_hit_index`, `_planes` and `_hit_counts` / `_hit_moments`."""

    def _face_keys(self, p_W, n_face_W) -> np.ndarray:
        """The occupied voxel behind each exposed-face point p_W (N, 3) of outward normal n_face_W (N, 3)."""
        return np.floor((p_W - 0.5 * self.resolution * n_face_W) / self.resolution).astype(np.int64)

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
