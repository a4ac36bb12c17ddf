"""Greedy next-best-view: sensors are added one at a time, each placed by CMA-ES on the marginal NPDE gain,
the others frozen (the NBV strategy of Sec. II that the paper says fragments space). Same evaluator as CC.
"""
from __future__ import annotations

import time
from typing import Sequence

import cma
import numpy as np

from .stop import StopCriteria
from .cost import NPDEEvaluator, Sensor, relative_contribution
from .result import PlacedSensor, PlacementResult
from .species import SensorType, unit_steps


def run_greedy(evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], *, seed: int,
               sigma0: tuple[float, float] = (1.0, 45.0),
               contribution_factor: float = 0.25, target_npde: float | None = None,
               stop: StopCriteria = StopCriteria(), max_sensors: int | None = None) -> PlacementResult:
    """Add sensors (the best of every type with a free slot, each by a CMA-ES stopped by `stop`) until the NPDE
    reaches `target_npde`, the fleet is used up, or the next one's contribution (eq. 11) is under factor / n."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    types = list(sensor_types)
    placed: list[PlacedSensor] = []
    densities: list[np.ndarray] = []
    partial = evaluator.combination.partial(np.zeros((0, evaluator.region.size)))
    current = evaluator.npde_of_partial(partial)
    evaluations, iterations, history, reason = 0, 0, [], ""
    capacity = {id(t): t.max_count for t in types}
    while True:
        if target_npde is not None and current <= target_npde:
            reason = "target"
            break
        free = [t for t in types if capacity[id(t)] > 0]
        if not free or (max_sensors is not None and len(placed) >= max_sensors):
            reason = "fleet"
            break
        best = None
        for t in free:
            def f(u, t=t):
                d = evaluator.density(Sensor(t.camera, t.X_WC(t.from_unit(u))))
                return evaluator.npde_of_partial(evaluator.combination.add(partial, d)), d
            es = cma.CMAEvolutionStrategy(t.to_unit(t.sample_initial(rng)), 1.0,
                                          {"bounds": [0.0, 1.0], "CMA_stds": unit_steps(t, sigma0), "seed": int(rng.integers(1, 2**31 - 1)),
                                           "verbose": -9, "tolfun": 0, "tolx": 0, "tolfunhist": 0,
                                           "tolstagnation": 10**9})
            t_best, since = (np.inf, None, None), 0
            while True:
                cands = es.ask()
                scored = [f(u) for u in cands]
                es.tell(cands, [s[0] for s in scored])
                evaluations += len(cands)
                iterations += 1
                since += 1
                k = int(np.argmin([s[0] for s in scored]))
                if scored[k][0] < t_best[0]:
                    t_best, since = (scored[k][0], np.array(cands[k]), scored[k][1]), 0
                if stop.reason(since_best=since, evaluations=evaluations, best=t_best[0], iteration=0):
                    break
            if best is None or t_best[0] < best[0]:
                best = (t_best[0], t, t_best[1], t_best[2])
        f_new, t, u, d = best
        n = len(placed) + 1
        if relative_contribution(current, f_new) < contribution_factor / n:
            reason = "contribution"
            break
        placed.append(PlacedSensor(t, t.from_unit(u)))
        densities.append(d)
        capacity[id(t)] -= 1
        partial = evaluator.combination.add(partial, d)
        current = f_new
        history.append([evaluations, current])
    for s, c in zip(placed, evaluator.contributions(densities) if densities else []):
        s.contribution = c
    return PlacementResult(algorithm="greedy", npde=current, sensors=placed, evaluations=evaluations,
                           iterations=iterations, wall_time_s=time.perf_counter() - t0, seed=seed,
                           history=history, stop_reason=reason)
