"""Beyond the paper: the refinement step after Alg. 1 (`optimiser.refine`; BUILD_NOTES.md, "Refinement and bounds").

Alg. 1 ends in a layout that its species cannot improve one at a time. The step re-chooses the robots' poses over
candidates (`swap.swapped_result`), polishes every sensor at once (`polish.polished_result`), and polishes again
from other starts, each led to (6) by the shortfall in the polish's fitness and kept only if lower:
- "mend": Alg. 1's lowest network, which broke (6);
- "grow": the layout plus the candidate that lowers eq. (9) most, where a type has a robot to spare.
The polish gets twice the densities Alg. 1 spent: a further start given those densities did no better on the
suite's scenes that reach the step (BUILD_NOTES.md, "The polish's budget").
The same step runs on a known map, in the closed loop and in 2D (which has no fleet: the polish alone).
Eq. (9) is multimodal and one run of Alg. 1 ends in one basin: `best_of_starts` runs Alg. 1 and the step again
from further seeds while the target is missed (BUILD_NOTES.md, "Restarts").
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from .placement.polish import polished_result
from .placement.result import PlacementResult
from .placement.stop import covered_threshold
from .placement.swap import canonical_order, grown_layout, swapped_result


def refined(evaluator, result: PlacementResult, o, *, apart=None, fleet=(), seed: int = 0) -> PlacementResult:
    """`result` (Alg. 1's) refined: given `fleet` (a 3D fleet's types) and (6), the swap (half at most of as
    many densities again as Alg. 1 spent), then the polish from Alg. 1's floor γ within twice that less the
    swap's (and as much again where robots of one kind can trade poses), then the mend and the grow, as much
    again each.
    A result that met the target or is covered is returned as it is; `o.max_evaluations` caps the whole."""
    if not o.refine or not result.sensors or result.stop_reason == "target" or \
            result.npde <= covered_threshold(o.target_npde, evaluator.region.size):
        return result
    left = result.evaluations if o.max_evaluations is None else \
        min(result.evaluations, o.max_evaluations - result.evaluations)  # one budget for Alg. 1 and the step
    if left <= 0:
        return result
    factor, start = (None if o.fixed_n else o.contribution_factor), result.evaluations
    result = replace(result, sensors=canonical_order(result.sensors, fleet))  # the step is a function of the layout
    if fleet and factor is not None:
        result = swapped_result(evaluator, result, fleet, seed=seed, apart=apart, contribution_factor=factor,
                                max_evaluations=left // 2)
    kw = dict(apart=apart, sigma0=tuple(o.gamma), patience=o.patience, contribution_factor=factor, seed=seed)
    room = lambda r: None if o.max_evaluations is None else o.max_evaluations - r.evaluations  # noqa: E731

    def polish(r: PlacementResult, budget: int, **start) -> PlacementResult:  # within the cap, its trades too
        cap = room(r)
        return polished_result(evaluator, r, max_evaluations=budget if cap is None else min(budget, cap), cap=cap,
                               **start, **kw)

    def again(r: PlacementResult, layout: list, step: str) -> PlacementResult:  # another start, as much again
        return polish(r, left, start=canonical_order(layout, fleet), step=step)

    out = polish(result, 2 * left - (result.evaluations - start))
    if factor is not None and result.lowest and result.lowest[0] < out.npde - 1e-12:
        out = again(out, result.lowest[1], "mend")
    if not fleet or factor is None:
        return out
    per = 1000 if room(out) is None else min(1000, room(out) // max(1, len(fleet)))  # candidates within the cap
    grown, spent = grown_layout(evaluator, out.sensors, fleet, rng=np.random.default_rng([seed, 29]), apart=apart,
                                per_type=per) if per > 0 else (None, 0)
    return again(replace(out, evaluations=out.evaluations + spent), grown, "grow") if grown else out


def start_seed(seed: int, k: int) -> int:
    """The seed of start k > 0 of a run seeded `seed`: its own stream, so that no two runs of a sweep share one."""
    return int(np.random.default_rng([seed, 31, k]).integers(2 ** 31))


def best_of_starts(start: Callable, o, evaluator, *, seed: int, validation=None) -> PlacementResult:
    """`start(seed, o)` (Alg. 1 and `refined`) from `seed`, then, while the kept layout misses the target, from
    `o.restarts` further seeds (`start_seed`) within what is left of `o.max_evaluations`. Kept: the lowest on
    `validation`'s samples (the optimiser's own without them), NPDE clipped at the target's threshold, then fewer
    sensors. Unlike the incumbent's order (`Incumbent.key_of`), uncovered layouts rank by the validation NPDE too:
    every start fitted the same own samples, so they cannot tell its luck from its layout. The result counts every
    start's evaluations and time, its history holds the kept layout's NPDE after each start, and after restarts
    its last event (k, "start", sensors, NPDE) says that start k was kept."""
    tol = covered_threshold(o.target_npde, (evaluator if validation is None else validation).region.size)

    def key(r: PlacementResult) -> tuple:
        f = r.npde if validation is None or not r.sensors else validation.npde([s.as_sensor() for s in r.sensors])
        return (max(f, tol), len(r.sensors), f)

    best = start(seed, o)
    spent, wall, history, best_key, kept, starts = best.evaluations, best.wall_time_s, list(best.history), \
        key(best), 0, 1
    for k in range(1, o.restarts + 1):
        left = None if o.max_evaluations is None else o.max_evaluations - spent
        if best.stop_reason == "target" or best_key[0] <= tol or (left is not None and left <= 0):
            break
        r = start(start_seed(seed, k), replace(o, max_evaluations=left))
        spent, wall, starts = spent + r.evaluations, wall + r.wall_time_s, starts + 1
        if (r_key := key(r)) < best_key:
            best, best_key, kept = r, r_key, k
        history.append([spent, best.npde])
    if starts == 1:
        return best
    return replace(best, evaluations=spent, wall_time_s=wall, history=history, seed=seed,
                   events=list(best.events) + [(kept, "start", len(best.sensors), best.npde)])
