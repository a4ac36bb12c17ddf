"""Lower bounds on the NPDE a fleet can reach: the "physical limit" of Sec. VI-B, over real footprints.

Eq. (7)-(9) score a sample 1 - f_e = min(1, f_c(S, i) / d(s_v, i)), and f_c (max, eq. 8, or a p-norm, p >= 1) is
at most the sum of the densities. So for any layout of candidate poses, 1 - NPDE <= the optimum of

    max  Σ_i w_i z_i / Σ_i w_i
    s.t. z_i <= Σ_k a_ki x_k,   0 <= z_i <= 1         (a sample counts once; overlapping footprints add up)
         Σ_{k of type t} x_k <= n_t                   (the fleet's size per type)
         Σ_{k in g} x_k <= 1 for every group g       (candidates too close for two robots)
         x_k in {0, 1} (or [0, 1]: the LP relaxation, a weaker bound)

with a_ki = min(1, d(s_k, i) / d(s_v, i)), candidate k's score alone. A layout's x is feasible, so the optimum (or
the solver's dual bound) bounds its NPDE from below, for layouts of the candidates (`bounds3d.fleet_bound` chooses
them): the NPDE the fleet would reach if its real footprints did not overlap. Under f_c = max each sample takes
its best sensor's score, an assignment (y_ki, Σ_k y_ki <= 1, y_ki <= x_k) too large for HiGHS; `max_fusion_bound`
bounds it through its Lagrangian dual.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, milp


def candidate_poses(types, region, rng: np.random.Generator, per_type: int, pool=(),
                    spread: float = 0.0) -> list[tuple[object, np.ndarray]]:
    """The `pool` poses ((type, params), e.g. CC's) still feasible, then `per_type` per type: four in five aimed
    at a random sample (`aim`, up to `spread` rad off its normal), one in five drawn over its free poses."""
    out = [(t, np.asarray(q, float)) for t, q in pool if t.feasible(q)]  # a pose since found blocked is out
    for t in types:
        drawn = 0
        while drawn < per_type:
            if rng.random() < 0.2:
                q = t.sample_initial(rng)
            else:
                j = int(rng.integers(region.size))
                q = t.aim(region.points_W[j], region.normals_W[j], float(region.required[j]), rng, spread=spread)
            if q is not None:
                out.append((t, q))
                drawn += 1
    return out


class CandidateProgramme:
    """This module's programme over `candidate_poses` on an evaluator's region, scores computed once (`spent`
    densities); keep-apart groups from `apart.conflict_groups(poses)` if it has one."""

    def __init__(self, evaluator, sensor_types, rng: np.random.Generator, per_type: int, pool=(), apart=None,
                 spread: float = 0.0):
        types = list(sensor_types)
        self.poses = candidate_poses(types, evaluator.region, rng, per_type, pool, spread)
        self.scores = candidate_scores(evaluator, self.poses)
        self.type_of = np.array([types.index(t) for t, _ in self.poses])
        self.counts = np.array([t.max_count for t in types])
        self.weights = evaluator.region.weights
        self.groups = apart.conflict_groups(self.poses) if hasattr(apart, "conflict_groups") else []
        self.spent = len(self.poses)

    def solve(self, *, integer: bool = True, time_limit: float = 120.0) -> dict:
        """`no_overlap_bound` of these candidates; adds `chosen`, the (type, params) of x > 0.5."""
        out = no_overlap_bound(self.scores, self.type_of, self.counts, self.weights, groups=self.groups,
                               integer=integer, time_limit=time_limit)
        out["chosen"] = [self.poses[k] for k in np.flatnonzero(out["x"] > 0.5)]
        return out

    def solve_max_fusion(self, iterations: int = 3000) -> dict:
        """`max_fusion_bound` of these candidates; adds `chosen`, the (type, params) of its greedy layout."""
        out = max_fusion_bound(self.scores, self.type_of, self.counts, self.weights, groups=self.groups,
                               iterations=iterations)
        out["chosen"] = [self.poses[k] for k in out["x"]]
        return out


def candidate_scores(evaluator, poses) -> sp.csr_matrix:
    """a_ki (K, m) of every candidate pose on the evaluator's region (eq. 2 with visibility, then eq. 7)."""
    from .cost import Sensor
    required, chunk = evaluator.region.required, 64  # densities a chunk at a time: a few MB, not K x m
    return sp.vstack([sp.csr_matrix(sample_scores(required, evaluator.densities(
        [Sensor(t.camera, t.X_WC(q)) for t, q in poses[a:a + chunk]]))) for a in range(0, len(poses), chunk)]
        + [sp.csr_matrix((0, evaluator.region.size))]).tocsr()


def sample_scores(required: np.ndarray, density: np.ndarray) -> np.ndarray:
    """a_ki = 1 - f_e of eq. (7) for one sensor alone: min(1, d / d_req); 1 where nothing is required."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(required > 0, density / required, 1.0)
    return np.clip(a, 0.0, 1.0)


def ball_groups(p: np.ndarray, distance: float, step: float = 0.125) -> list[np.ndarray]:
    """Groups of candidates p (K, d) that cannot both hold a robot when centres stay `distance` apart: those
    within distance/2 of a node of a grid of spacing step x distance (a pair closer than (1 - step √d) x
    distance always shares one). Index arrays of >= 2 candidates, each group once."""
    from scipy.spatial import cKDTree
    p = np.asarray(p, float)
    h = step * distance
    lo, hi = p.min(axis=0) - h, p.max(axis=0) + h
    axes = [np.arange(a, b + h, h) for a, b in zip(lo, hi)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, p.shape[1])
    tree = cKDTree(p)
    seen, groups = set(), []
    for g in tree.query_ball_point(nodes, 0.5 * distance * (1 - 1e-9)):
        if len(g) > 1:
            key = tuple(sorted(g))
            if key not in seen:
                seen.add(key)
                groups.append(np.array(key))
    return groups  # groups inside others are redundant rows; HiGHS' presolve drops them


def fleet_rows(type_of: np.ndarray, counts: np.ndarray, groups, K: int, extra: int):
    """(matrix, upper limits) of the rows Σ_{k of type t} x_k <= n_t and Σ_{k in g} x_k <= 1 per keep-apart
    group g, over x (K) followed by `extra` other variables."""
    type_of = np.asarray(type_of, int)
    rows = [sp.csr_matrix((np.ones(K), (type_of, np.arange(K))), shape=(len(counts), K))]
    limits = [np.asarray(counts, float)]
    if len(groups):
        rows.append(group_matrix(groups, K))
        limits.append(np.ones(len(groups)))
    left = sp.vstack(rows)
    return sp.hstack([left, sp.csr_matrix((left.shape[0], extra))]).tocsr(), np.concatenate(limits)


def no_overlap_bound(scores, type_of: np.ndarray, counts: np.ndarray, weights: np.ndarray | None = None, *,
                     groups=(), integer: bool = True, time_limit: float = 120.0) -> dict:
    """The programme above: `scores` a_ki (K, m), `type_of` (K,) type indices, `counts` (T,) robots per type,
    `groups` one robot each; `integer`: x binary (HiGHS, stopped after `time_limit` s), else the LP. Returns
    `bound` (the LP optimum or the MILP's dual bound), `value` (its solution's NPDE, overlaps additive), `x`
    and `optimal`."""
    A = sp.csr_matrix(scores)
    K, m = A.shape
    w = np.ones(m) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    # variables [x (K), z (m)]; rows: z_i - Σ_k a_ki x_k <= 0, then the fleet's (fleet_rows)
    fleet, fleet_limits = fleet_rows(type_of, counts, groups, K, m)
    rows, limits = [sp.hstack([-A.T, sp.identity(m)]), fleet], [np.zeros(m), fleet_limits]
    res = milp(np.concatenate([np.zeros(K), -w]),
               constraints=LinearConstraint(sp.vstack(rows).tocsc(), -np.inf, np.concatenate(limits)),
               integrality=np.concatenate([np.full(K, 1 if integer else 0), np.zeros(m)]), bounds=Bounds(0.0, 1.0),
               options={"time_limit": time_limit, "mip_rel_gap": 1e-3})
    optimal = res.status == 0
    # The bound: HiGHS's dual bound (valid when stopped early too), or a proven optimum; else nothing (-1 = all
    # samples covered, NPDE >= 0). Without a solution (stopped before finding one), x = 0 is always feasible.
    dual = getattr(res, "mip_dual_bound", None) if integer else None
    if dual is not None and np.isfinite(dual):
        lower = dual
    else:
        lower = res.fun if optimal and res.fun is not None else -1.0
    x = res.x[:K] if res.x is not None else np.zeros(K)
    value = 1.0 + res.fun if res.x is not None else 1.0
    return {"bound": float(max(0.0, 1.0 + lower)), "value": float(max(0.0, value)), "x": x, "optimal": optimal}


def group_matrix(groups, K: int) -> sp.csr_matrix:
    """G (len(groups), K): G_gk = 1 when candidate k is in keep-apart group g."""
    r = np.concatenate([np.full(len(g), j) for j, g in enumerate(groups)]) if len(groups) else np.zeros(0, int)
    c = np.concatenate(groups) if len(groups) else np.zeros(0, int)
    return sp.csr_matrix((np.ones(len(c)), (r, c)), shape=(len(groups), K))


def greedy_max_fusion(A: sp.csr_matrix, type_of: np.ndarray, counts, w: np.ndarray, G: sp.csr_matrix):
    """(coverage, indices) of the greedy layout under f_c = max: the candidate of largest gain in
    Σ_i w_i max_k a_ki, while its type has room and it shares no keep-apart group with one chosen."""
    K, m = A.shape
    rows = np.repeat(np.arange(K), np.diff(A.indptr))
    left, banned = np.asarray(counts, float).copy(), np.zeros(K, bool)
    cover, chosen, Gt = np.zeros(m), [], G.T.tocsr()
    for _ in range(int(left.sum())):
        gain = np.bincount(rows, weights=w[A.indices] * np.maximum(0.0, A.data - cover[A.indices]), minlength=K)
        gain[banned | (left[type_of] <= 0)] = -1.0
        k = int(np.argmax(gain))
        if gain[k] <= 0.0:
            break
        chosen.append(k)
        left[type_of[k]] -= 1
        banned[k] = True
        banned[G[Gt[k].indices].indices] = True
        a, b = A.indptr[k], A.indptr[k + 1]
        cover[A.indices[a:b]] = np.maximum(cover[A.indices[a:b]], A.data[a:b])
    return float(w @ cover), chosen


def max_fusion_bound(scores, type_of: np.ndarray, counts: np.ndarray, weights: np.ndarray | None = None, *,
                     groups=(), iterations: int = 3000) -> dict:
    """A lower bound on the NPDE of every layout of candidates under f_c = max (eq. 8), keeping apart: the
    Lagrangian dual of the exact programme

        max Σ_i Σ_k w_i a_ki y_ki  s.t. Σ_k y_ki <= 1,  0 <= y_ki <= x_k,  the fleet's rows (`fleet_rows`), x binary.

    Relaxing Σ_k y_ki <= 1 with λ_i >= 0 and the keep-apart rows with μ_g >= 0 leaves

        L(λ, μ) = Σ_i λ_i + Σ_g μ_g + the n_t largest positive v_k of each type t,
        v_k = Σ_i max(0, w_i a_ki - λ_i) - Σ_{g ∋ k} μ_g,

    and every L is at least the best layout's coverage (weak duality): so 1 - L bounds its NPDE from below
    whatever (λ, μ) the descent stops at. Projected subgradient steps, Polyak's towards the coverage of a greedy
    layout (`greedy_max_fusion`), halved after 30 steps without progress.

    Returns `bound`, `value` (the greedy layout's NPDE: the gap to `bound` is what the dual leaves open), `x`
    (that layout's candidate indices) and `optimal` (the gap is closed to 1e-4)."""
    A = sp.csr_matrix(scores, dtype=float)
    A.eliminate_zeros()
    K, m = A.shape
    w = np.ones(m) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    type_of, counts = np.asarray(type_of, int), np.asarray(counts, int)
    G = group_matrix(groups, K)
    reached, chosen = greedy_max_fusion(A, type_of, counts, w, G)
    B = A.multiply(w[None, :]).tocsr()  # w_i a_ki, same pattern as A
    rows = np.repeat(np.arange(K), np.diff(B.indptr))
    lam, mu = 0.5 * np.asarray(B.max(axis=0).todense()).ravel(), np.zeros(G.shape[0])
    best, scale, stall = np.inf, 1.0, 0
    for _ in range(iterations):
        r = np.maximum(0.0, B.data - lam[B.indices])
        v = np.bincount(rows, weights=r, minlength=K) - G.T @ mu
        x = np.zeros(K, bool)
        for t, n in enumerate(counts):  # the inner maximum: each type's n_t best positive candidates
            idx = np.flatnonzero((type_of == t) & (v > 0))
            x[idx if n >= len(idx) else idx[np.argpartition(-v[idx], n - 1)[:n]]] = True
        L = lam.sum() + mu.sum() + v[x].sum()
        if L < best - 1e-12:
            best, stall = L, 0
        else:
            stall += 1
            if stall >= 30:
                scale, stall = 0.5 * scale, 0
        if best - reached <= 1e-4 or scale < 1e-6:
            break
        g = 1.0 - np.bincount(B.indices[(r > 0) & x[rows]], minlength=m)  # ∂L/∂λ
        h = 1.0 - G @ x.astype(float)  # ∂L/∂μ
        g[(lam <= 0) & (g > 0)], h[(mu <= 0) & (h > 0)] = 0.0, 0.0  # projected on λ, μ >= 0
        norm = float(g @ g + h @ h)
        if norm == 0.0:
            break
        step = scale * (L - reached) / norm
        lam, mu = np.maximum(0.0, lam - step * g), np.maximum(0.0, mu - step * h)
    return {"bound": float(max(0.0, 1.0 - best)), "value": 1.0 - reached, "x": np.array(chosen, int),
            "optimal": bool(best - reached <= 1e-4)}
