"""The visibility cost of Sec. IV: required density, error, combination, NPDE and contribution.

Each equation is one small function over numpy arrays; `NPDEEvaluator` composes them and caches per-sensor
densities so that Alg. 1 scores a candidate of one species at the price of one sensor (Sec. V-B).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from .camera import Camera, as_matrix, pixel_density_many


# --- eq. (7), (8), (9), (11), (6) ---------------------------------------------------------------------------

def bounded_error(required: np.ndarray, combined: np.ndarray) -> np.ndarray:
    """Eq. (7): f_e = max(0, (d(s_v, i) - f_c(S, i)) / d(s_v, i)) per sample, in [0, 1]; 0 where nothing is
    required."""
    with np.errstate(divide="ignore", invalid="ignore"):
        e = (required - combined) / required
    e = np.where(required > 0, e, 0.0)
    return np.clip(e, 0.0, 1.0)


def combine_max(densities: np.ndarray) -> np.ndarray:
    """Eq. (8): f_c(S, i) = max over sensors of d(s_i, i); densities (n, m) -> (m,). Empty S gives 0."""
    densities = np.asarray(densities, dtype=float)
    if densities.shape[0] == 0:
        return np.zeros(densities.shape[1])
    return densities.max(axis=0)


def combine_pnorm(densities: np.ndarray, p: float) -> np.ndarray:
    """The p-norm combination of [9], (Σ_i d(s_i, i)^p)^(1/p); p = ∞ is eq. (8), p = 1 adds the densities."""
    if math.isinf(p):
        return combine_max(densities)
    densities = np.asarray(densities, dtype=float)
    return (densities**p).sum(axis=0) ** (1.0 / p)


def npde(errors: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Eq. (9): the Monte-Carlo normalised pixel density error, the (`weights`-weighted) mean of f_e."""
    if weights is None:
        return float(np.mean(errors))
    return float(np.dot(errors, weights) / weights.sum())


def relative_contribution(npde_without: float, npde_with: float) -> float:
    """Eq. (11): c = (f(H \\ h_i) - f(H)) / (1 - f(H)), the share of the remaining error a sensor removes."""
    denom = 1.0 - npde_with
    if denom <= 0.0:
        return 0.0
    return (npde_without - npde_with) / denom


def contribution_threshold(factor: float, n: int) -> float:
    """T_c of constraint (6) for a network of n sensors: factor / n (the paper's 1 / (4n) at factor 0.25)."""
    return factor / max(1, n)


def satisfies_contribution_constraint(contributions: Sequence[float], threshold: float) -> bool:
    """Constraint (6): every sensor of the network reduces the relative error by at least T_c."""
    return all(c >= threshold for c in contributions)


# --- combination as a reducible accumulator (what the cache stores) ------------------------------------------

@dataclass(frozen=True)
class Combination:
    """f_c as an accumulator (max for p = inf, eq. 8; Σ d^p for the p-norm of [9]) that absorbs one more sensor
    in O(m): what scores a candidate against the cached representatives."""

    p: float = math.inf

    def partial(self, densities: np.ndarray) -> np.ndarray:
        densities = np.asarray(densities, dtype=float)
        if densities.shape[0] == 0:
            return np.zeros(densities.shape[1])
        return densities.max(axis=0) if math.isinf(self.p) else (densities**self.p).sum(axis=0)

    def add(self, partial: np.ndarray, density: np.ndarray) -> np.ndarray:
        return np.maximum(partial, density) if math.isinf(self.p) else partial + density**self.p

    def value(self, partial: np.ndarray) -> np.ndarray:
        return partial if math.isinf(self.p) else partial ** (1.0 / self.p)


# --- the region and the evaluator ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Region:
    """The samples i_j of eq. (9): points_W, unit normals_W (m, 3), required (m,) d(s_v, i_j) in px/unit², optional
    (m,) weights, and the surface `area` (unit²) that turns mean area-per-pixel into [10]'s integral."""

    points_W: np.ndarray
    normals_W: np.ndarray
    required: np.ndarray
    weights: np.ndarray | None = None
    area: float = float("nan")
    viewer: np.ndarray | None = None  # (m,) int: the viewer each sample is for (several viewers), else None

    def __post_init__(self):
        m = len(self.points_W)
        if self.points_W.shape != (m, 3) or self.normals_W.shape != (m, 3) or self.required.shape != (m,):
            raise ValueError("Region needs (m, 3) points and normals and (m,) required densities")
        if np.any(self.required < 0):
            raise ValueError("required densities must be >= 0")

    @property
    def size(self) -> int:
        return len(self.points_W)


def merged_regions(regions: Sequence[Region], weights: Sequence[float]) -> Region:
    """Eq. (9) for several viewers: their samples side by side, viewer k's weighing weights[k] in all (its own
    sample weights scaled to that), whatever its number of samples. One region comes back as it is."""
    if len(regions) == 1:
        return regions[0]
    w = [wk * (r.weights / r.weights.sum() if r.weights is not None else np.full(r.size, 1.0 / r.size))
         for r, wk in zip(regions, weights)]
    return Region(np.vstack([r.points_W for r in regions]), np.vstack([r.normals_W for r in regions]),
                  np.concatenate([r.required for r in regions]), np.concatenate(w),
                  area=float(sum(r.area for r in regions)),
                  viewer=np.concatenate([np.full(r.size, k) for k, r in enumerate(regions)]))


def uniform_required_density(m: int, density: float) -> np.ndarray:
    """d(s_v, i) = d for every sample: the uniform requirement of Sec. VI-A and the building case."""
    if density < 0:
        raise ValueError(f"required density must be >= 0, got {density}")
    return np.full(m, float(density))


class Visibility(Protocol):
    """v(s, p) of eq. (2) for every sample at once: (m,) bool for a camera at X_WC."""

    def __call__(self, camera: Camera, X_WC: np.ndarray, where: np.ndarray | None = None) -> np.ndarray:
        """(m,) bool: which samples the camera at X_WC sees unobstructed; only those `where` (indices) if
        given, (len(where),) bool."""


@dataclass(frozen=True)
class Sensor:
    """One placed sensor: its camera and pose X_WC (4x4)."""

    camera: Camera
    X_WC: np.ndarray


class NPDEEvaluator:
    """Eq. (9) on a fixed region, the one evaluator of every algorithm. `visibility` masks each density (eq. 2;
    None: the 2D floor, no occluders); `combination` is f_c."""

    def __init__(self, region: Region, *, combination: Combination = Combination(),
                 visibility: Visibility | None = None):
        self.region = region
        self.combination = combination
        self.visibility = visibility
        self._p_WQ = np.ascontiguousarray(region.points_W.T)
        self._n_W = np.ascontiguousarray(region.normals_W.T)
        self.density_evaluations = 0  # how many single-sensor densities were computed

    def density(self, sensor: Sensor) -> np.ndarray:
        """Eq. (2): one sensor's density at every sample, (m,)."""
        return self.densities([sensor])[0]

    def densities(self, sensors: Sequence[Sensor]) -> np.ndarray:
        """Eq. (2) for K sensors, (K, m): eq. (1)-(3) once per camera over its poses, v only where d > 0, in
        one call when the backend can (`seen_many`)."""
        X = np.array([as_matrix(s.X_WC) for s in sensors]).reshape(len(sensors), 4, 4)
        D = np.zeros((len(sensors), self.region.size))
        for camera in {s.camera for s in sensors}:
            k = [i for i, s in enumerate(sensors) if s.camera == camera]
            D[k] = pixel_density_many(camera, X[k], self._p_WQ, self._n_W)
        self.density_evaluations += len(sensors)
        if self.visibility is None:
            return D
        rows, cols = np.nonzero(D)
        where = np.split(cols, np.cumsum(np.bincount(rows, minlength=len(X)))[:-1])  # per sensor, its d > 0
        seen_many = getattr(self.visibility, "seen_many", None)
        if seen_many is not None:
            seen = seen_many(X[:, :3, 3], where)
        else:
            seen = np.concatenate([self.visibility(s.camera, M, w) if len(w) else np.zeros(0, bool)
                                   for s, M, w in zip(sensors, X, where)] + [np.zeros(0, bool)])
        D[rows[~seen], cols[~seen]] = 0.0
        return D

    def combined(self, densities: Sequence[np.ndarray]) -> np.ndarray:
        """f_c over a list of per-sensor densities."""
        stack = np.asarray(densities).reshape(len(densities), self.region.size)
        return self.combination.value(self.combination.partial(stack))

    def npde_of_partial(self, partial: np.ndarray) -> float:
        """Eq. (9) from an accumulated combination."""
        return npde(bounded_error(self.region.required, self.combination.value(partial)), self.region.weights)

    def npde_of_densities(self, densities: Sequence[np.ndarray]) -> float:
        return npde(bounded_error(self.region.required, self.combined(densities)), self.region.weights)

    def npde_with_each(self, partial: np.ndarray, densities: np.ndarray, chunk: int = 256) -> np.ndarray:
        """Eq. (9) of a network (f_c's accumulator `partial`) with each row of `densities` (K, m) added in turn,
        (K,); `chunk` rows at a time, so the temporaries stay a few MB."""
        w = self.region.weights
        out = np.empty(len(densities))
        for a in range(0, len(densities), chunk):
            combined = self.combination.value(self.combination.add(partial, densities[a:a + chunk]))
            e = bounded_error(self.region.required, combined)
            out[a:a + chunk] = e.mean(axis=1) if w is None else e @ w / w.sum()
        return out

    def npde(self, sensors: Sequence[Sensor]) -> float:
        """Eq. (9) for a whole network, every density computed anew (no cache)."""
        return self.npde_of_densities([self.density(s) for s in sensors])

    def contributions(self, densities: Sequence[np.ndarray]) -> list[float]:
        """Eq. (11) for every sensor of a network given its cached densities."""
        f_all = self.npde_of_densities(densities)
        return [relative_contribution(self.npde_of_densities([d for j, d in enumerate(densities) if j != i]),
                                      f_all) for i in range(len(densities))]

    def per_sample_error(self, densities: Sequence[np.ndarray]) -> np.ndarray:
        return bounded_error(self.region.required, self.combined(densities))


class CachedNetwork:
    """The representatives' densities, so that one candidate costs one sensor (Alg. 1 line 6): `score(i, d)`
    is eq. (9) of H with h_i replaced by a candidate of density d, from f_c over H \\ h_i."""

    def __init__(self, evaluator: NPDEEvaluator):
        self.evaluator = evaluator
        self.densities: dict[int, np.ndarray] = {}
        self._others: dict[int, np.ndarray] = {}

    def set(self, key: int, density: np.ndarray) -> None:
        self.densities[key] = density
        self._others.clear()

    def remove(self, key: int) -> None:
        self.densities.pop(key, None)
        self._others.clear()

    def others_partial(self, key: int) -> np.ndarray:
        if key not in self._others:
            rest = [d for k, d in self.densities.items() if k != key]
            stack = np.asarray(rest).reshape(len(rest), self.evaluator.region.size)
            self._others[key] = self.evaluator.combination.partial(stack)
        return self._others[key]

    def score(self, key: int, density: np.ndarray) -> float:
        partial = self.evaluator.combination.add(self.others_partial(key), density)
        return self.evaluator.npde_of_partial(partial)

    def npde(self) -> float:
        return self.evaluator.npde_of_densities(list(self.densities.values()))

    def contributions(self) -> dict[int, float]:
        keys = list(self.densities)
        values = self.evaluator.contributions([self.densities[k] for k in keys])
        return dict(zip(keys, values))
