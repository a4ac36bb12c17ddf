"""Beyond the paper: a joint polish of CC's final layout, one CMA-ES (pycma) over every sensor at once.

Alg. 1 improves one species at a time against the others' representatives. Where two footprints meet, a better
layout often needs both sensors to move together (one drone up while the other comes down), and no single
species' step is accepted for that. Started at CC's incumbent with a small step, a CMA-ES over all sensors makes
those moves (the building's known map: BUILD_NOTES.md, "Session 6"). pycma rather than the species' elitist
(1+λ) rule, because its weighted recombination and full covariance learn the joint moves: from one building
start the (1+λ) rule stalled at 0.138-0.141, where variants of this polish reached 0.114-0.132 (BUILD_NOTES.md,
"How the polish was chosen"). The sensors keep their number and types. A candidate that collides (its type's
`feasible`) or puts two robots too close (`apart`) is penalised and never taken, nor one that breaks constraint
(6): the result is as feasible as the start.

Then the fill (`filled_result`): Alg. 1 drops a robot that contributes less than T_c and may stop before it
finds that robot a place again, so the fleet's unused robots are added where they lower eq. (9) most and the
whole layout is polished again, steered back into (6) by a penalty on its shortfall. On the building's known
map this took 13 of the 15 seven-robot layouts of 25 runs to eight (BUILD_NOTES.md, "Session 7").
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import cma
import numpy as np

from .bounds import candidate_poses
from .cost import NPDEEvaluator, Sensor, satisfies_contribution_constraint
from .recombine import satisfy_contribution_constraint
from .result import PlacedSensor, PlacementResult, score_layout
from .species import JointParams, unit_steps


@dataclass
class Polished:
    """The polish's outcome: `layout` (contributions set), its `npde`, the sensor densities it cost
    (`evaluations`, the start's among them), `generations`, and `history` [[evaluations, npde of the best],
    ...], whose first entry is the start."""

    layout: list[PlacedSensor]
    npde: float
    evaluations: int
    generations: int
    history: list[list[float]] = field(default_factory=list)
    unconstrained: list = field(default_factory=list)  # the params of the best that fits, (6) or not


def close_pairs(types, params, apart) -> int:
    """How many pairs of the sensors (types[i], params[i]) break `apart` (CC's keep-apart hook)."""
    return sum(not apart(types[i], params[i], types[j], params[j])
               for i in range(len(params)) for j in range(i + 1, len(params)))


def violations(types, params, apart=None) -> int:
    """How many sensors collide plus how many pairs stand too close: the polish's penalty counts them."""
    bad = sum(not t.feasible(q) for t, q in zip(types, params))
    return bad + (close_pairs(types, params, apart) if apart is not None else 0)


def contribution_shortfall(contributions, threshold: float, npde: float) -> float:
    """How far a network is from constraint (6), as NPDE: (1 - f) x sum of max(0, T_c - c_i), the error its
    weakest sensors would still have to remove (c_i eq. 11, so c_i (1 - f) is an error)."""
    return (1.0 - npde) * float(sum(max(0.0, threshold - c) for c in contributions))


def canonical_order(sensors, fleet) -> list[PlacedSensor]:
    """`sensors` by their type's place in `fleet`, then by parameters: one order whatever CC's species' (a
    result.json lists robots by name), so that a step after CC (the polish's pycma is not invariant to the
    order) is a function of the layout."""
    order = {id(t): i for i, t in enumerate(fleet)}
    return sorted(sensors, key=lambda s: (order.get(id(s.sensor_type), len(order)),
                                          tuple(np.asarray(s.params, float))))


def polish_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], *, apart=None,
                  sigma0: tuple[float, float] = (0.05, 2.0),
                  patience: int = 100, min_improvement: float = 1e-4, max_evaluations: int | None = None,
                  contribution_factor: float | None = 0.25, restarts: int = 3, popsize: int | None = None,
                  penalise_shortfall: bool = False, seed: int = 0) -> Polished:
    """Minimise eq. (9) over the concatenated normalised parameters of `layout`'s sensors with pycma's CMA-ES,
    from the layout itself with step `sigma0` in (m, degrees) (default: CC's floor γ, where Alg. 1's species
    stopped shrinking; `popsize` None is pycma's).

    A candidate that collides or stands too close gets 1 + 0.1 x its `violations`, worse than any layout and
    more so the more is wrong, so CMA-ES turns back. The best is taken only among candidates that fit and meet
    constraint (6) (every relative contribution, eq. 11, at least contribution_factor / n; None: no such rule,
    as for a fixed n). Periodic parameters (yaw) are unbounded and wrap; the others stay in the box.

    A run stops when `patience` generations (twice as many at its start, where the step first has to shrink
    for robots pressed against each other) improved the NPDE by less than `min_improvement` in all. Then
    CMA-ES starts again from the best, `restarts` times: where one run ends depends much on its seed and
    settings (0.114 to 0.132 from one building start). All stops once `max_evaluations` sensor densities were spent.

    A start that breaks (6) is not a result: the polish then returns the best layout that meets it, or `npde`
    inf if none did; until one does, restarts go from the best candidate pycma saw. `penalise_shortfall` adds
    2 x `contribution_shortfall` to what pycma sees, so that it climbs back into (6) (a robot just inserted by
    `filled_layout` contributes too little at first); collisions then cost 3 + 0.1 x violations, above any
    penalised layout (T_c <= 1 / n)."""
    joint = JointParams([s.sensor_type for s in layout])
    types, periodic = joint.types, joint.periodic

    def densities(params) -> list[np.ndarray]:
        return [evaluator.density(Sensor(t.camera, t.X_WC(q))) for t, q in zip(types, params)]

    def meets_6(contributions) -> bool:
        return contribution_factor is None or satisfies_contribution_constraint(
            contributions, contribution_factor / len(contributions))

    best_q = [np.asarray(s.params, float).copy() for s in layout]
    best_d = densities(best_q)
    start_f = evaluator.npde_of_densities(best_d)
    free_f, free_q = (start_f if types else math.inf), best_q  # the best that fits, (6) or not
    best_f = start_f if not types or contribution_factor is None or meets_6(evaluator.contributions(best_d)) \
        else math.inf
    evaluations, generations, history = len(types), 0, [[len(types), best_f]]
    seen_f, seen_q = math.inf, best_q  # the best fitness pycma saw: where restarts go while nothing meets (6)
    collision = 3.0 if penalise_shortfall else 1.0
    shortfall = penalise_shortfall and contribution_factor is not None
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
                    fitness.append(collision + 0.1 * bad)
                    continue
                d = densities(params)
                evaluations += len(d)
                f = evaluator.npde_of_densities(d)
                c = evaluator.contributions(d) if shortfall or (f < best_f and contribution_factor is not None) \
                    else None  # eq. (11) once: it costs n combinations
                if f < best_f and meets_6(c):
                    best_f, best_q, best_d = f, params, d
                if f < free_f:
                    free_f, free_q = f, params
                if shortfall:
                    f += 2.0 * contribution_shortfall(c, contribution_factor / len(d), f)
                if f < seen_f:
                    seen_f, seen_q = f, params
                fitness.append(f)
            es.tell(candidates, fitness)
            generations += 1
            since += 1
            if best_f < math.inf and best_f <= mark - min_improvement:
                mark, since = best_f, 0
            history.append([evaluations, best_f])
    out = [PlacedSensor(t, q) for t, q in zip(types, best_q)]
    for s, c in zip(out, evaluator.contributions(best_d) if out else []):
        s.contribution = c
    return Polished(out, best_f, evaluations, generations, history, free_q)


def filled_layout(evaluator: NPDEEvaluator, layout: list[PlacedSensor], fleet, *, apart=None,
                  rng: np.random.Generator, per_type: int = 1000,
                  max_evaluations: int | None = None) -> tuple[list[PlacedSensor], int]:
    """Beyond the paper: the fleet's unused robots added to `layout`, one at a time, each at whichever of
    `per_type` candidate poses per type with room (`bounds.candidate_poses`: aimed at samples as CC's species
    start, or free) lowers eq. (9) most while standing free and apart from the others; it stops when no
    candidate lowers it. Alg. 1 drops a robot whose contribution is below T_c (constraint 6) and may not find
    it a place again before its stop rule; once the others are polished there is often room. Types are
    matched by identity (CC's own objects). With `max_evaluations`, the candidates are fewer so that they and
    the layout's densities fit in it. Returns the layout and the sensor densities it cost."""
    room = {id(t): t.max_count - sum(s.sensor_type is t for s in layout) for t in fleet}
    types = [t for t in fleet if room[id(t)] > 0]
    out = list(layout)
    if max_evaluations is not None and types:
        per_type = min(per_type, (max_evaluations - len(layout)) // len(types))
    if not types or per_type < 1:
        return out, 0
    poses = candidate_poses(types, evaluator.region, rng, per_type)  # free poses only
    dens = [evaluator.density(Sensor(t.camera, t.X_WC(q))) for t, q in poses]
    out_d = [evaluator.density(s.as_sensor()) for s in out]
    spent, f = len(dens) + len(out_d), evaluator.npde_of_densities(out_d)
    while True:
        best = None
        for k, (t, q) in enumerate(poses):
            if room[id(t)] <= 0 or (apart is not None and not all(apart(t, q, s.sensor_type, s.params)
                                                                   for s in out)):
                continue
            f_k = evaluator.npde_of_densities(out_d + [dens[k]])
            if f_k < f and (best is None or f_k < best[0]):
                best = (f_k, k)
        if best is None:
            return out, spent
        f, k = best
        t, q = poses[k]
        out.append(PlacedSensor(t, q))
        out_d.append(dens[k])
        room[id(t)] -= 1


def polished_result(evaluator: NPDEEvaluator, result: PlacementResult, *, fleet=(), fill_candidates: int = 1000,
                    **kwargs) -> PlacementResult:
    """`result` (CC's) with its layout polished (`polish_layout`): evaluations, history and wall time go on
    from where CC stopped, and an event (iterations, "polish", sensors, NPDE after it) records the step. A
    result without sensors (no incumbent) is returned as it is. With a `fleet` and constraint (6) in force,
    `filled_result` follows in what is left of `max_evaluations`."""
    if not result.sensors:
        return result
    t0 = time.perf_counter()
    p = polish_layout(evaluator, result.sensors, **kwargs)
    better = p.npde < result.npde
    npde = p.npde if better else result.npde
    history = list(result.history) + went_on(result.evaluations, result.npde, p)
    out = continued(result, t0, "polish", npde=npde, sensors=p.layout if better else result.sensors,
                     evaluations=result.evaluations + p.evaluations, history=history)
    cap = kwargs.get("max_evaluations")
    left = None if cap is None else cap - p.evaluations
    if fleet and kwargs.get("contribution_factor", 0.25) is not None and (left is None or left > 0):
        out = filled_result(evaluator, out, fleet, fill_candidates=fill_candidates,
                            **{**kwargs, "max_evaluations": left})
    return out


def filled_result(evaluator: NPDEEvaluator, result: PlacementResult, fleet, *, fill_candidates: int = 1000,
                  **kwargs) -> PlacementResult:
    """Beyond the paper: `result` with the robots of `fleet` (its types' `max_count`s) that its layout leaves
    unused added (`filled_layout`, `fill_candidates` per type) and the whole layout polished again
    (`polish_layout` with `kwargs`, pycma penalised for constraint (6)'s shortfall). That is taken if it meets
    (6) and is better. An event (iterations, "fill", sensors, NPDE) records the step; evaluations, history and
    wall time go on, and `max_evaluations` caps the step's densities."""
    t0 = time.perf_counter()
    start = canonical_order(result.sensors, fleet)
    cap = kwargs.get("max_evaluations")
    filled, spent = filled_layout(evaluator, start, fleet, apart=kwargs.get("apart"),
                                  rng=np.random.default_rng([kwargs.get("seed", 0), 23]), per_type=fill_candidates,
                                  max_evaluations=None if cap is None else cap // 2)  # half for the polish
    npde, sensors, evaluations, history = result.npde, start, result.evaluations + spent, list(result.history)
    left = None if cap is None else cap - spent
    if len(filled) > len(sensors) and (left is None or left > 0):
        q = polish_layout(evaluator, filled, **{**kwargs, "max_evaluations": left, "penalise_shortfall": True})
        history += went_on(evaluations, npde, q)
        evaluations += q.evaluations
        if q.npde < npde:
            npde, sensors = q.npde, q.layout
        elif (factor := kwargs.get("contribution_factor", 0.25)) is not None:
            # no better layout met (6): its best without (6), the weakest dropped as Alg. 1 drops them
            before = evaluator.density_evaluations
            kept = satisfy_contribution_constraint(
                evaluator, [PlacedSensor(s.sensor_type, p) for s, p in zip(q.layout, q.unconstrained)], factor)
            f_kept = score_layout(evaluator, kept)
            evaluations += evaluator.density_evaluations - before
            if f_kept < npde:
                npde, sensors = f_kept, kept
                history.append([evaluations, npde])
    return continued(result, t0, "fill", npde=npde, sensors=sensors, evaluations=evaluations, history=history)


def went_on(evaluations: int, incumbent: float, p: Polished) -> list[list[float]]:
    """A polish's history after its start, as a result's: counted on from `evaluations`, never above the
    `incumbent` it had to beat (nor 1, where the polish had nothing that met (6) yet)."""
    return [[evaluations + e, min(f, incumbent, 1.0)] for e, f in p.history[1:]]


def continued(result: PlacementResult, t0: float, step: str, *, npde, sensors, evaluations, history):
    """`result` gone on by one post-step (`step`: "polish" or "fill") begun at perf_counter `t0`: its
    event is (iterations, step, sensors, NPDE after it)."""
    return dataclasses.replace(
        result, npde=npde, sensors=sensors, evaluations=evaluations, history=history,
        wall_time_s=result.wall_time_s + time.perf_counter() - t0,
        events=list(result.events) + [(result.iterations, step, len(sensors), npde)])
