"""Beyond the paper: the fleet's robots re-chosen among candidate poses, by local search on eq. (9) itself.

Alg. 1 moves species by small steps, so it keeps the places they first found (a footprint half over another's
stays so). Which poses to hold is a facility-location choice: add a candidate where a type has room, or put one
in a robot's place, whichever lowers eq. (9) most, until no move does; the joint polish (`polish.py`) then
refines it. Measured on the suite: BUILD_NOTES.md, "Refinement and bounds".
"""
from __future__ import annotations

import time

import numpy as np

from .apart import apart_mask
from .bounds import candidate_poses
from .cost import NPDEEvaluator, Sensor, satisfies_contribution_constraint
from .polish import continued
from .result import PlacedSensor, PlacementResult


def swapped_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], fleet, *, rng: np.random.Generator,
                   apart=None, per_type: int = 1000, contribution_factor: float | None = 0.25,
                   max_evaluations: int | None = None) -> tuple[list[PlacedSensor], float | None, int]:
    """The best layout the 1-swap local search finds over the layout's poses (those still free) and `per_type`
    candidates per type of `fleet` with robots left (`bounds.candidate_poses`), each type's `max_count` kept. A
    move adds a candidate or replaces a robot by one: the one lowering eq. (9) most that keeps robots apart and
    meets (6) (T_c = contribution_factor / n; None: no rule). It runs from the layout and from no robot (a
    greedy of max coverage first) and keeps the better; `max_evaluations` cuts the candidates. Returns the
    layout, its NPDE (None when nothing beat the layout, returned in `canonical_order`) and the densities it
    cost (0 without room for a candidate)."""
    types, layout = [t for t in fleet if t.max_count > 0], canonical_order(layout, fleet)
    if max_evaluations is not None:
        per_type = min(per_type, (max_evaluations - len(layout)) // max(1, len(types)))
    if not types or per_type < 1:
        return layout, None, 0
    poses = [(s.sensor_type, np.asarray(s.params, float)) for s in layout if s.sensor_type.feasible(s.params)]
    start = list(range(len(poses)))
    poses += candidate_poses(types, evaluator.region, rng, per_type)
    D = evaluator.densities([Sensor(t.camera, t.X_WC(q)) for t, q in poses])
    search = _LocalSearch(evaluator, poses, D, apart, contribution_factor)
    members, f = min([search.run(start), search.run([])], key=lambda r: (r[1], len(r[0])))
    if members == start and len(start) == len(layout):  # nothing beat the layout
        return layout, None, len(poses)
    out = [PlacedSensor(*poses[k]) for k in members]
    for s, c in zip(out, evaluator.contributions(list(D[members]))):
        s.contribution = c
    return out, f, len(poses)


def grown_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], fleet, *, rng: np.random.Generator,
                 apart=None, per_type: int = 1000) -> tuple[list[PlacedSensor] | None, int]:
    """Beyond the paper: `layout` plus the candidate (`per_type` per type with room) that lowers eq. (9) most, kept
    apart, whatever (6) says (None without room), and the densities it cost: the polish's start towards one robot
    more, where the network left too little error for a newcomer to remove T_c of it alone."""
    types = [t for t in fleet if t.max_count > sum(s.sensor_type is t for s in layout)]
    if not types:
        return None, 0
    poses = [(s.sensor_type, np.asarray(s.params, float)) for s in layout]
    poses += candidate_poses(types, evaluator.region, rng, per_type)
    D = evaluator.densities([Sensor(t.camera, t.X_WC(q)) for t, q in poses])
    g = _LocalSearch(evaluator, poses, D, apart, None).scores(list(range(len(layout))))
    k = int(np.argmin(g))
    return (list(layout) + [PlacedSensor(*poses[k])] if np.isfinite(g[k]) else None), len(poses)


def canonical_order(sensors, fleet) -> list[PlacedSensor]:
    """`sensors` by their type's place in `fleet`, then by parameters: so that the swap and the polish (pycma
    is not invariant to the order) are functions of the layout, whatever CC's species' order."""
    order = {id(t): i for i, t in enumerate(fleet)}
    return sorted(sensors, key=lambda s: (order.get(id(s.sensor_type), len(order)),
                                          tuple(np.asarray(s.params, float))))


class _LocalSearch:
    """The moves of `swapped_layout` over fixed candidates: `poses` (type, params) with densities `D` (K, m)."""

    def __init__(self, evaluator, poses, D, apart, contribution_factor):
        self.evaluator, self.poses, self.D = evaluator, poses, D
        self.apart, self.factor = apart, contribution_factor
        self.type_ids = np.array([id(t) for t, _ in poses])
        self.max_count = {id(t): t.max_count for t, _ in poses}
        self._apart_from: dict[int, np.ndarray] = {}

    def apart_from(self, j: int) -> np.ndarray:
        """(K,) which candidates keep apart from candidate j (never j itself)."""
        if j not in self._apart_from:
            tj, qj = self.poses[j]
            ok = apart_mask(self.apart, tj, qj, self.poses)
            ok[j] = False
            self._apart_from[j] = ok
        return self._apart_from[j]

    def allowed(self, rest: list[int]) -> np.ndarray:
        """(K,) candidates that may join `rest`: their type has room and they keep apart from every robot."""
        ok = np.ones(len(self.poses), bool)
        for j in rest:
            ok &= self.apart_from(j)
        for tid, cap in self.max_count.items():
            if sum(self.type_ids[j] == tid for j in rest) >= cap:
                ok &= self.type_ids != tid
        return ok

    def scores(self, rest: list[int]) -> np.ndarray:
        """(K,) eq. (9) of `rest` with each candidate added; inf for those that may not join (`allowed`)."""
        g = self.evaluator.npde_with_each(self.evaluator.combination.partial(self.D[rest]), self.D)
        g[~self.allowed(rest)] = np.inf
        return g

    def meets_6(self, members: list[int]) -> bool:
        if self.factor is None or len(members) < 2:
            return True
        c = self.evaluator.contributions(list(self.D[members]))
        return satisfies_contribution_constraint(c, self.factor / len(members))

    def run(self, members: list[int]) -> tuple[list[int], float]:
        """Best-improvement moves from `members` until none lowers eq. (9); (members, their NPDE)."""
        ev = self.evaluator
        f = ev.npde_of_densities(list(self.D[members]))
        while True:
            best, move = f - 1e-9, None
            for pos in [None, *range(len(members))]:  # None: add; else replace members[pos]
                rest = members if pos is None else members[:pos] + members[pos + 1:]
                g = self.scores(rest)
                if self.factor is not None and rest:  # the new robot's own eq. (11) under T_c: (6) fails
                    f_rest = ev.npde_of_densities(list(self.D[rest]))
                    with np.errstate(divide="ignore", invalid="ignore"):
                        own = (f_rest - g) / (1.0 - g)
                    g[own < self.factor / (len(rest) + 1) - 1e-12] = np.inf
                for k in np.argsort(g, kind="stable"):
                    if g[k] >= best:
                        break
                    if self.meets_6(rest + [int(k)]):
                        best, move = g[k], rest + [int(k)]
                        break
            if move is None:
                return members, f
            members, f = move, float(best)


def swapped_result(evaluator: NPDEEvaluator, result: PlacementResult, fleet, *, seed: int = 0,
                   **kwargs) -> PlacementResult:
    """`result` (CC's) with its layout re-chosen by `swapped_layout` (`kwargs`), recorded by a "swap" event."""
    t0 = time.perf_counter()
    layout, npde, spent = swapped_layout(evaluator, result.sensors, fleet, rng=np.random.default_rng([seed, 23]),
                                         **kwargs)
    if spent == 0:
        return result
    npde = result.npde if npde is None else npde
    evaluations = result.evaluations + spent
    return continued(result, t0, "swap", npde=npde, sensors=layout, evaluations=evaluations,
                     history=list(result.history) + [[evaluations, npde]])
