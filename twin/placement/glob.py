"""Glob: one standard CMA-ES (pycma) over every sensor's parameters at once, fixed n (Sec. VI-A, VI-B).

A fair baseline (issue 15): CC's evaluator, boxes and σ0 in (m, degrees); its budget in CC's unit (a network of
n sensors costs n densities); CC's feasibility in 3D (`polish.violations` penalised, never the best).
"""
from __future__ import annotations

import math
import time
from typing import Sequence

import cma
import numpy as np

from .apart import apart_start
from .stop import StopCriteria, covered_threshold
from .cost import NPDEEvaluator, Sensor
from .polish import penalty, violations
from .result import PlacedSensor, PlacementResult, score_layout
from .species import JointParams, SensorType, unit_steps


def run_glob(evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], *, seed: int,
             sigma0: tuple[float, float] = (1.0, 45.0),
             stop: StopCriteria = StopCriteria(), popsize: int | None = None,
             initial_params: Sequence[np.ndarray] | None = None, apart=None,
             validation: NPDEEvaluator | None = None) -> PlacementResult:
    """Minimise eq. (9) over the concatenated parameters of `sensor_types` (one entry per sensor).

    Sensors start where CC's species would (`apart_start`); pycma keeps them in [0, 1]. `stop` counts patience
    and iterations in generations and `max_evaluations` in densities (`history` [[evaluations, best NPDE], ...]
    from the start). A candidate with `polish.violations` (CC's `apart` hook) gets `polish.penalty` without
    densities and is never the best; with no feasible candidate the result has no sensors and NPDE inf. The target stops it by CC's rule (`stop.covered_threshold`, on `validation` too if given).
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    types = list(sensor_types)
    n = len(types)
    joint = JointParams(types)
    if initial_params is None:
        initial_params = []
        for t in types:
            initial_params.append(apart_start(t, rng, list(zip(types, initial_params)), apart))
    x0 = joint.encode(initial_params)
    opts = {"bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9,
            "CMA_stds": np.concatenate([unit_steps(t, sigma0) for t in types]),
            "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10**9}  # only `stop` ends a run
    opts.update({} if popsize is None else {"popsize": popsize})
    es = cma.CMAEvolutionStrategy(x0, 1.0, opts)

    decode = joint.decode
    evaluations = 0

    def f(u) -> tuple[float, bool]:
        """What pycma sees for candidate u, and whether u is feasible (only then are its n densities spent)."""
        nonlocal evaluations
        params = decode(u)
        bad = violations(types, params, apart)
        if bad:
            return penalty(bad), False
        evaluations += n
        return evaluator.npde([Sensor(t.camera, t.X_WC(p)) for t, p in zip(types, params)]), True

    tolerance = covered_threshold(stop.target_npde, evaluator.region.size)

    def covered(f_u: float, u) -> bool:
        """CC's rule for the target: u (NPDE f_u) covered on the samples and on the validation draw."""
        nonlocal evaluations
        if f_u > tolerance:
            return False
        if validation is None:
            return True
        evaluations += n
        return validation.npde([Sensor(t.camera, t.X_WC(p)) for t, p in zip(types, decode(u))]) <= tolerance

    start_f, start_ok = f(x0)
    best_f, best_u = (start_f, x0) if start_ok else (math.inf, None)
    met = start_ok and covered(start_f, x0)
    iteration, since_best, reason = 0, 0, ""
    history = [[evaluations, min(best_f, 1.0)]]
    while True:
        candidates = es.ask()
        scored = [f(u) for u in candidates]
        fitness = [v for v, _ in scored]
        es.tell(candidates, fitness)
        iteration += 1
        since_best += 1
        feasible = [k for k, (_, ok) in enumerate(scored) if ok]
        if feasible:
            k = min(feasible, key=lambda j: fitness[j])
            if fitness[k] < best_f:
                best_f, best_u, since_best = fitness[k], np.array(candidates[k]), 0
                met = covered(best_f, best_u)
        history.append([evaluations, min(best_f, 1.0)])
        reason = stop.reason(since_best=since_best, evaluations=evaluations, best=best_f, iteration=iteration,
                             target_met=met)
        if reason:
            break
    sensors = []
    if best_u is None:
        reason = f"{reason}: no feasible layout found"
    else:
        sensors = [PlacedSensor(t, p) for t, p in zip(types, decode(best_u))]
        score_layout(evaluator, sensors)
    return PlacementResult(algorithm="glob", npde=best_f, sensors=sensors, evaluations=evaluations,
                           iterations=iteration, wall_time_s=time.perf_counter() - t0, seed=seed,
                           history=history, stop_reason=reason)
