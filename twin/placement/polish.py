"""Beyond the paper: a joint polish of CC's final layout, one CMA-ES (pycma) over every sensor at once.

Alg. 1 improves one species at a time against the others' representatives. Where two footprints meet, a better
layout often needs both sensors to move together (one drone up while the other comes down), and no single
species' step is accepted for that. Started at the incumbent with a small step, a CMA-ES over all sensors makes
those moves: on the building's known map it takes seeds 0-3 of CC from 0.145 / 0.164 / 0.141 / 0.120 to
0.119 / 0.143 / 0.123 / 0.110 (BUILD_NOTES.md, "Session 6"). pycma, because its weighted recombination and full
covariance learn the joint moves: the elitist (1+λ) rule of the species got 0.138 from the same start. The
sensors keep their number and types. A candidate that collides (its type's `feasible`) or puts two robots too
close (`apart`) is penalised and never returned, and the result meets constraint (6).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import cma
import numpy as np

from .cost import NPDEEvaluator, Sensor
from .result import PlacedSensor, PlacementResult


@dataclass
class Polished:
    """The polish's outcome: `layout` (contributions set), its `npde`, the sensor densities it cost
    (`evaluations`), `generations`, and `history` [[evaluations, npde of the best], ...] from 0."""

    layout: list[PlacedSensor]
    npde: float
    evaluations: int
    generations: int
    history: list[list[float]] = field(default_factory=list)


def violations(types, params, apart=None) -> int:
    """How many sensors collide plus how many pairs stand too close: the polish's penalty counts them."""
    bad = sum(not t.feasible(q) for t, q in zip(types, params))
    if apart is not None:
        bad += sum(not apart(types[i], params[i], types[j], params[j])
                   for i in range(len(params)) for j in range(i + 1, len(params)))
    return bad


class _Joint:
    """The layout's sensors as one vector of normalised parameters, and the rules a candidate must meet."""

    def __init__(self, evaluator: NPDEEvaluator, layout: list[PlacedSensor], apart, contribution_factor):
        self.evaluator, self.apart, self.factor = evaluator, apart, contribution_factor
        self.types = [s.sensor_type for s in layout]
        self.cuts = np.cumsum([0] + [t.dim for t in self.types])
        self.periodic = np.concatenate([t.periodic for t in self.types]) if self.types else np.zeros(0, bool)

    def encode(self, params) -> np.ndarray:
        return np.concatenate([t.to_unit(q) for t, q in zip(self.types, params)])

    def decode(self, u) -> list[np.ndarray]:
        u = np.where(self.periodic, np.mod(u, 1.0), np.asarray(u, float))
        return [t.from_unit(u[self.cuts[i]:self.cuts[i + 1]]) for i, t in enumerate(self.types)]

    def densities(self, params) -> list[np.ndarray]:
        return [self.evaluator.density(Sensor(t.camera, t.X_WC(q))) for t, q in zip(self.types, params)]

    def meets_6(self, densities) -> bool:
        """Constraint (6): every relative contribution (eq. 11) at least factor / n."""
        if self.factor is None or len(densities) < 2:
            return True
        return min(self.evaluator.contributions(densities)) >= self.factor / len(densities)


def polish_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], *, apart=None, sigma0: float = 0.01,
                  patience: int = 100, min_improvement: float = 1e-4, max_evaluations: int | None = None,
                  contribution_factor: float | None = 0.25, restarts: int = 3, popsize: int | None = None,
                  seed: int = 0) -> Polished:
    """Minimise eq. (9) over the concatenated normalised parameters of `layout`'s sensors with pycma's CMA-ES,
    from the layout itself with step `sigma0` (a fraction of each type's box). A candidate that collides or
    stands too close gets 1 + 0.1 x its `violations`, worse than any layout and more so the more is wrong, so
    CMA-ES turns back; the best is taken only among candidates that fit and meet constraint (6) (every relative
    contribution, eq. 11, at least contribution_factor / n; None: no such rule, as for a fixed n). Periodic
    parameters (yaw) are unbounded and wrap. A run stops when `patience` generations (twice as many at its start)
    improved the NPDE by less than `min_improvement` in all; then CMA-ES starts again from the best with `sigma0`, `restarts` times (where
    one run ends depends much on its seed: 0.114-0.132 from the same start on the building). Everything stops when `max_evaluations` sensor densities were spent."""
    joint = _Joint(evaluator, layout, apart, contribution_factor)
    best_q = [np.asarray(s.params, float).copy() for s in layout]
    best_f = evaluator.npde_of_densities(joint.densities(best_q))
    evaluations, generations, history = len(best_q), 0, [[len(best_q), best_f]]
    bounds = [[None if p else 0.0 for p in joint.periodic], [None if p else 1.0 for p in joint.periodic]]
    rng = np.random.default_rng([seed, 17])
    spent = lambda: max_evaluations is not None and evaluations >= max_evaluations
    for _ in range(1 + restarts if best_q else 0):
        es = cma.CMAEvolutionStrategy(joint.encode(best_q), sigma0,
                                      {"bounds": bounds, "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9,
                                       "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10**9,
                                       **({"popsize": popsize} if popsize else {})})
        mark = best_f
        since = -patience  # the first step is too long for robots pressed against each other: it takes time to shrink
        while since < patience and not spent():
            candidates = es.ask()
            fitness = []
            for u in candidates:
                params = joint.decode(u)
                bad = violations(joint.types, params, apart)
                if bad:
                    fitness.append(1.0 + 0.1 * bad)
                    continue
                d = joint.densities(params)
                evaluations += len(d)
                fitness.append(evaluator.npde_of_densities(d))
                if fitness[-1] < best_f and joint.meets_6(d):
                    best_f, best_q = fitness[-1], params
            es.tell(candidates, fitness)
            generations += 1
            since += 1
            if best_f <= mark - min_improvement:
                mark, since = best_f, 0
            history.append([evaluations, best_f])
        if spent():
            break
    out = [PlacedSensor(t, q) for t, q in zip(joint.types, best_q)]
    for s, c in zip(out, evaluator.contributions(joint.densities(best_q)) if out else []):
        s.contribution = c
    return Polished(out, best_f, evaluations, generations, history)


def polished_result(evaluator: NPDEEvaluator, result: PlacementResult, **kwargs) -> PlacementResult:
    """`result` (CC's) with its layout polished (`polish_layout`): evaluations, history and wall time go on
    from where CC stopped, and an event (iterations, "polish", sensors, NPDE) records the step."""
    t0 = time.perf_counter()
    p = polish_layout(evaluator, result.sensors, **kwargs)
    history = list(result.history) + [[result.evaluations + e, min(f, 1.0)] for e, f in p.history[1:]]
    better = p.npde < result.npde
    return dataclasses.replace(
        result, npde=p.npde if better else result.npde, sensors=p.layout if better else result.sensors,
        evaluations=result.evaluations + p.evaluations, history=history,
        wall_time_s=result.wall_time_s + time.perf_counter() - t0,
        events=list(result.events) + [(result.iterations, "polish", len(p.layout), p.npde)])
