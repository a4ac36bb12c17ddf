"""Glob: one standard CMA-ES (pycma) over every sensor's parameters at once, fixed n (Sec. VI-A, VI-B).

The same evaluator as CC; sensors are normalised to their types' boxes, so σ0 = 0.3 means the same thing.
"""
from __future__ import annotations

import time
from typing import Sequence

import cma
import numpy as np

from .cc import StopCriteria
from .cost import NPDEEvaluator, Sensor
from .result import PlacedSensor, PlacementResult, score_layout
from .species import JointParams, SensorType, unit_steps


def run_glob(evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], *, seed: int,
             sigma0: tuple[float, float] = (1.0, 45.0),
             stop: StopCriteria = StopCriteria(), popsize: int | None = None,
             initial_params: Sequence[np.ndarray] | None = None) -> PlacementResult:
    """Minimise eq. (9) over the concatenated parameters of `sensor_types` (one entry per sensor).

    Sensors start where CC's species would (each type's `sample_initial`); pycma's own box handling keeps
    them in [0, 1]. `sigma0` is the initial step in (m, degrees), as CC's. The run stops by `stop` counted in CMA-ES generations.
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    types = list(sensor_types)
    joint = JointParams(types)
    if initial_params is None:
        initial_params = [t.sample_initial(rng) for t in types]
    x0 = joint.encode(initial_params)
    opts = {"bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9,
            "CMA_stds": np.concatenate([unit_steps(t, sigma0) for t in types]), "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10**9}
    if popsize is not None:
        opts["popsize"] = popsize
    es = cma.CMAEvolutionStrategy(x0, 1.0, opts)

    decode = joint.decode

    def f(u):
        return evaluator.npde([Sensor(t.camera, t.X_WC(p)) for t, p in zip(types, decode(u))])

    best_f, best_u = f(x0), x0
    evaluations, iteration, since_best, history, reason = 1, 0, 0, [], ""
    while True:
        candidates = es.ask()
        fitness = [f(u) for u in candidates]
        es.tell(candidates, fitness)
        evaluations += len(candidates)
        iteration += 1
        since_best += 1
        k = int(np.argmin(fitness))
        if fitness[k] < best_f:
            best_f, best_u, since_best = fitness[k], np.array(candidates[k]), 0
        history.append([evaluations, best_f])
        reason = stop.reason(since_best=since_best, evaluations=evaluations, best=best_f, iteration=iteration)
        if reason:
            break
    sensors = [PlacedSensor(t, p) for t, p in zip(types, decode(best_u))]
    score_layout(evaluator, sensors)
    return PlacementResult(algorithm="glob", npde=best_f, sensors=sensors, evaluations=evaluations,
                           iterations=iteration, wall_time_s=time.perf_counter() - t0, seed=seed,
                           history=history, stop_reason=reason)
