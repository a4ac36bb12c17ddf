"""Beyond the paper: a joint polish of CC's final layout, one CMA-ES (pycma) over every sensor at once.

Alg. 1 moves one species at a time, but where two footprints meet both sensors must move together (one drone up
while the other comes down). pycma's weighted recombination and full covariance learn such joint moves: from one
building start the species' (1+λ) rule stalled at 0.138-0.141, this polish reached 0.114-0.132 (session 6). The
sensors keep their number and types; collisions, robots too close and breaks of (6) are never taken. Before it,
`swap.py` re-chooses which poses the fleet holds.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass, field

import cma
import numpy as np

from .apart import close_pairs
from .cost import NPDEEvaluator, Sensor, contribution_threshold
from .result import PlacedSensor, PlacementResult
from .species import JointParams, unit_steps


@dataclass
class Polished:
    """The polish's outcome: `layout` (contributions set), its `npde`, the densities it cost (the start's
    among them), `generations`, and `history` [[evaluations, npde of the best], ...] from the start."""

    layout: list[PlacedSensor]
    npde: float
    evaluations: int
    generations: int
    history: list[list[float]] = field(default_factory=list)


def penalty(bad: int) -> float:
    """The polish's and Glob's fitness for `bad` > 0 violations: above any layout's (at most 1 + T_c), rising."""
    return 2.0 + 0.1 * bad


def violations(types, params, apart=None) -> int:
    """How many sensors collide plus how many pairs stand too close: the polish's penalty counts them."""
    bad = sum(not t.feasible(q) for t, q in zip(types, params))
    return bad + (close_pairs(types, params, apart) if apart is not None else 0)


def polish_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], *, apart=None,
                  sigma0: tuple[float, float] = (0.05, 2.0),
                  patience: int = 100, min_improvement: float = 1e-4, max_evaluations: int | None = None,
                  contribution_factor: float | None = 0.25, restarts: int = 3, popsize: int | None = None,
                  seed: int = 0) -> Polished:
    """Minimise eq. (9) over the joint normalised parameters of `layout` with pycma, from the layout with step
    `sigma0` (m, degrees; default CC's floor γ).

    Fitness: eq. (9) plus (6)'s shortfall (T_c = contribution_factor / n less the least contribution, eq. 11),
    so CMA-ES turns towards (6); `penalty` where a candidate collides or stands too close. Only candidates that
    fit and meet (6) (None: no rule) are taken. Yaw wraps; the rest stays in the box. A run stops when `patience` generations (twice as many at its start)
    gained less than `min_improvement`; CMA-ES then restarts from the best `restarts` times (one building
    start ends anywhere in 0.114-0.132), until `max_evaluations` densities are spent. A start that breaks (6)
    is no result: the best layout meeting it comes back (`npde` inf if none), and restarts go from the best
    candidate pycma saw until one does."""
    joint = JointParams([s.sensor_type for s in layout])
    types, periodic = joint.types, joint.periodic

    def densities(params) -> np.ndarray:
        return evaluator.densities([Sensor(t.camera, t.X_WC(q)) for t, q in zip(types, params)])

    def shortfall_6(contributions) -> float:
        """How far the least relative contribution (eq. 11) falls short of T_c (0 when (6) holds)."""
        if contribution_factor is None or not contributions:
            return 0.0
        return max(0.0, contribution_threshold(contribution_factor, len(contributions)) - min(contributions))

    best_q = [np.asarray(s.params, float).copy() for s in layout]
    best_d = densities(best_q)
    start_f = evaluator.npde_of_densities(best_d)
    fits = not violations(types, best_q, apart)  # a mend's start may hold a pose the map has since blocked
    best_f = start_f if not types or fits and shortfall_6(evaluator.contributions(best_d)) <= 0.0 else math.inf
    evaluations, generations, history = len(types), 0, [[len(types), best_f]]
    seen_f, seen_q = math.inf, best_q  # the best fitness pycma saw: where restarts go while nothing meets (6)
    bounds = [[None if p else 0.0 for p in periodic], [None if p else 1.0 for p in periodic]]
    rng = np.random.default_rng([seed, 17])
    stds = np.concatenate([unit_steps(t, sigma0) for t in types]) if types else None

    def spent() -> bool:
        return max_evaluations is not None and evaluations >= max_evaluations

    for _ in range(1 + restarts if types else 0):
        if spent():
            break
        x0 = joint.encode(best_q if best_f < math.inf else seen_q)
        x0 = np.where(periodic, np.mod(x0, 1.0), np.clip(x0, 0.0, 1.0))  # pycma refuses a start outside its box
        opts = {"bounds": bounds, "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9, "CMA_stds": stds}
        es = cma.CMAEvolutionStrategy(x0, 1.0, opts | ({"popsize": popsize} if popsize else {}))
        mark, since = best_f, -patience
        while since < patience and not spent():
            candidates = es.ask()
            fitness = []
            for u in candidates:
                params = joint.decode(np.where(periodic, np.mod(u, 1.0), u))
                bad = violations(types, params, apart)
                if bad:
                    fitness.append(penalty(bad))
                    continue
                d = densities(params)
                evaluations += len(d)
                f = evaluator.npde_of_densities(d)
                short = shortfall_6(evaluator.contributions(d))
                if f < best_f and short <= 0.0:
                    best_f, best_q, best_d = f, params, d
                if f + short < seen_f:
                    seen_f, seen_q = f + short, params
                fitness.append(f + short)  # a layout short of (6) by s counts as s worse: CMA-ES turns to (6)
            es.tell(candidates, fitness)
            generations += 1
            since += 1
            if best_f < math.inf and best_f <= mark - min_improvement:
                mark, since = best_f, 0
            history.append([evaluations, best_f])
    out = [PlacedSensor(t, q) for t, q in zip(types, best_q)]
    for s, c in zip(out, evaluator.contributions(best_d) if out else []):
        s.contribution = c
    return Polished(out, best_f, evaluations, generations, history)


def exchanges(layout: list[PlacedSensor], apart=None) -> list[list[PlacedSensor]]:
    """The layouts made from `layout` by two robots of one kind and two types (cameras or mounts) trading
    poses, each pose in its new type's box and the layout still fitting. Moving continuously and kept apart, two
    robots side by side never trade places in Alg. 1 or the polish."""
    out = []
    for i, j in itertools.combinations(range(len(layout)), 2):
        a, b = layout[i], layout[j]
        if a.sensor_type is b.sensor_type or a.sensor_type.kind != b.sensor_type.kind:
            continue
        new = list(layout)
        new[i], new[j] = PlacedSensor(a.sensor_type, b.params), PlacedSensor(b.sensor_type, a.params)
        types, params = [s.sensor_type for s in new], [np.asarray(s.params, float) for s in new]
        boxed = all(np.all(t.periodic | ((t.lower <= q) & (q <= t.upper))) for t, q in zip(types, params))
        if boxed and not violations(types, params, apart):
            out.append(new)
    return out


def polished_result(evaluator: NPDEEvaluator, result: PlacementResult, *, max_evaluations: int | None = None,
                    cap: int | None = None, start: list[PlacedSensor] | None = None, step: str = "polish",
                    **kwargs) -> PlacementResult:
    """`result` (CC's) with its layout polished (`polish_layout`, `kwargs`) from `start` if given (the mend's,
    which breaks (6)), else from its own; kept if better, recorded by an event named `step`. Each trade of the
    polished layout (`exchanges`) is polished too, sharing as many densities again (less if `cap` says so).
    A result without sensors is returned as it is."""
    if not result.sensors and not start:
        return result
    t0 = time.perf_counter()
    p = polish_layout(evaluator, start or result.sensors, max_evaluations=max_evaluations, **kwargs)
    more = max_evaluations if cap is None or max_evaluations is None else min(max_evaluations, cap - p.evaluations)
    traded = exchanges(p.layout, kwargs.get("apart")) if more is not None and more > 0 and p.npde < math.inf else []
    for layout in traded:
        q = polish_layout(evaluator, layout, max_evaluations=more // len(traded), **kwargs)
        history = p.history + [[p.evaluations + e, min(f, p.npde)] for e, f in q.history[1:]]
        p = dataclasses.replace(q if q.npde < p.npde else p, evaluations=p.evaluations + q.evaluations,
                                history=history)
    better = p.npde < result.npde
    npde = p.npde if better else result.npde
    history = list(result.history) + went_on(result.evaluations, result.npde, p)
    return continued(result, t0, step, npde=npde, sensors=p.layout if better else result.sensors,
                     evaluations=result.evaluations + p.evaluations, history=history)


def went_on(evaluations: int, incumbent: float, p: Polished) -> list[list[float]]:
    """A polish's history after its start, as a result's: counted on from `evaluations`, never above the
    `incumbent` it had to beat (nor 1, where the polish had nothing that met (6) yet)."""
    return [[evaluations + e, min(f, incumbent, 1.0)] for e, f in p.history[1:]]


def continued(result: PlacementResult, t0: float, step: str, *, npde, sensors, evaluations, history):
    """`result` gone on by one post-step (`step`: "swap", "polish" or "mend") begun at perf_counter `t0`: its
    event is (iterations, step, sensors, NPDE after it)."""
    return dataclasses.replace(
        result, npde=npde, sensors=sensors, evaluations=evaluations, history=history,
        wall_time_s=result.wall_time_s + time.perf_counter() - t0,
        events=list(result.events) + [(result.iterations, step, len(sensors), npde)])
