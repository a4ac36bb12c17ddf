"""The cooperative coevolution controller (CC), Alg. 1 of Sec. V-B: one (1+λ)-CMA-ES species per sensor.

`CooperativeCMA.step` follows Alg. 1 line by line (line numbers in comments). A species' fitness is eq. (9) of
its candidate with the others' representatives, whose densities are cached: a candidate costs one density.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import numpy as np

from .cc_species import CCConfig, Species, SpeciesPool, rest_generations  # callers import them from here too
from .cmaes import success_target
from .cost import CachedNetwork, NPDEEvaluator, contribution_threshold
from .incumbent import Incumbent
from .result import PlacedSensor, PlacementResult
from .species import SensorType


class CooperativeCMA(SpeciesPool):
    """Alg. 1 over heterogeneous `sensor_types` (each `max_count` caps its species); the species and 𝔋 are
    `SpeciesPool`'s, the best layout `Incumbent`'s."""

    def __init__(self, evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], config: CCConfig = CCConfig(),
                 *, seed: int = 0, on_iteration: Callable[["CooperativeCMA"], None] | None = None,
                 initial_params: Sequence[tuple[SensorType, np.ndarray]] | None = None,
                 apart: Callable[[SensorType, np.ndarray, SensorType, np.ndarray], bool] | None = None,
                 validation: NPDEEvaluator | None = None):
        super().__init__(evaluator, sensor_types, config, np.random.default_rng(seed), apart)
        self.seed = seed
        self.iteration = 0
        self.history: list[list[float]] = []
        self.events: list[tuple[int, str, int, float]] = []  # (iteration, what, sensors after, network NPDE)
        self.on_iteration = on_iteration
        self._rest_after = rest_generations(config.lambda_, success_target(config.lambda_))
        self._initial = initial_params
        # the best layout so far; `validation` (samples the species never see) decides whether it is covered
        self.incumbent = Incumbent(evaluator, validation, config.stop.target_npde, fixed_n=config.fixed_n,
                                   contribution_factor=config.contribution_factor, spend=self._spend)

    def _spend(self, n: int) -> None:
        self.evaluations += n

    @property
    def best_npde(self) -> float:
        return self.incumbent.npde

    @property
    def best_layout(self) -> list[PlacedSensor]:
        return self.incumbent.layout

    @property
    def tolerance(self) -> float:
        """The NPDE that counts as covered (`Incumbent.tolerance`)."""
        return self.incumbent.tolerance

    def target_met(self) -> bool:
        """The stop at the target, beyond the paper (`Incumbent.target_met`)."""
        return self.incumbent.target_met(self._since_best)

    def _stagnating(self, npde_by_iteration: list[float], last_change: int) -> bool:
        """Line 15: the network's NPDE is not T_i lower (relatively) than it was I = 5n iterations ago; n counts
        the species that search (not `resting`), since only they can improve it."""
        searching = sum(not s.resting for s in self.population)
        window = max(1, int(math.ceil(self.config.stagnation_window * searching)))
        if self.iteration - last_change < window:
            return False
        then = npde_by_iteration[self.iteration - window]
        now = npde_by_iteration[self.iteration]
        return now >= (1.0 - self.config.stagnation_improvement) * then  # >=: a zero NPDE stagnates too

    # --- Alg. 1 ----------------------------------------------------------------------------------------------
    def begin(self) -> None:
        """Lines 1-2: n random species; each one's random individual is its representative."""
        self._t0 = time.perf_counter()
        if self._initial:
            for sensor_type, params in self._initial:
                self._add_species(sensor_type, np.asarray(params, float))
        else:
            for _ in range(self.config.n_initial):
                self._add_species()
        self.incumbent.reset()
        self._npde_by_iteration = [self.network_npde()]
        self._since_best, self._last_change, self.stop_reason = 0, 0, ""
        self.lowest: tuple = ()  # (NPDE, layout) of that network, met (6) or not
        self._best_network = math.inf  # lowest NPDE of 𝔋 so far, feasible or not: the stop rule's "best solution"

    def step(self) -> bool:
        """One pass of the main loop (lines 4-21); True when a stop rule fires (line 3)."""
        cfg = self.config
        if not self.population:  # the closed loop may have removed every species (unreachable, failed robots)
            self._add_species()
        for sp in [s for s in self.population if not s.resting]:  # line 4 (resting species wait: `rest`)
            sp.es.f = self.cache.score(sp.key, self.cache.densities[sp.key])
            candidates = sp.es.ask()  # line 5: variate h^i with N(0, σ²C)
            ok = []
            for j, u in enumerate(candidates):  # a colliding pose is never taken
                params = sp.type.from_unit(u)
                good = sp.type.feasible(params)
                if good and not self._apart_from_all(sp.type, params, skip=sp):
                    params = self._pushed_apart(sp.type, params, skip=sp)
                    good = params is not None
                    if good:  # the repaired candidate replaces the sampled one
                        candidates[j] = sp.type.to_unit(params)
                if good:
                    ok.append(j)
            # line 6: each candidate with 𝔋 \ h^i, the λ densities in one call
            evaluated = self.evaluator.densities([sp.sensor(candidates[j]) for j in ok])
            densities, fitness = [None] * len(candidates), [math.inf] * len(candidates)
            for j, d in zip(ok, evaluated):
                densities[j], fitness[j] = d, self.cache.score(sp.key, d)
            self.evaluations += len(ok)
            before = sp.es.f
            if sp.es.tell(candidates, fitness):  # lines 7-13
                self._set_density(sp, densities[int(np.argmin(fitness))])
            sp.failed = 0 if min(fitness) < before else sp.failed + 1
            sp.resting = cfg.rest and sp.failed >= self._rest_after and sp.es.pinned
        self.iteration += 1  # line 14: 𝔋 <- best of every species (the cache holds them)
        current = self.network_npde()
        self._npde_by_iteration.append(current)
        self._since_best += 1
        if current < self._best_network:
            self._best_network, self._since_best = current, min(self._since_best, 0)
            self.lowest = (current, self._placed())
        self._consider(current)
        self.history.append([self.evaluations, min(self.best_npde, 1.0)])
        if self.on_iteration is not None:
            self.on_iteration(self)
        self.stop_reason = cfg.stop.reason(since_best=self._since_best, evaluations=self.evaluations,
                                           best=self.best_npde, iteration=self.iteration,
                                           target_met=self.target_met())
        if self.stop_reason:
            return True
        if not cfg.fixed_n and self._stagnating(self._npde_by_iteration, self._last_change):  # line 15
            contrib = self.contributions()
            threshold = contribution_threshold(cfg.contribution_factor, len(self.population))  # T_c = 1/(4n)
            weak = [s for s in self.population if contrib[s.key] < threshold]
            for sp in weak:
                self._remove_species(sp)  # lines 16-17: 𝔓 and 𝔋 lose the unproductive species (waking the rest)
                self.events.append((self.iteration, "remove", len(self.population), current))
            # the smaller network is scored before a species is added (it may be the best yet)
            new_best = bool(weak) and self._consider(self.network_npde())
            # Beyond the paper: once the incumbent meets the target, a stagnating network tries once per
            # incumbent to do with one sensor fewer (its weakest dropped), with two patience windows.
            inc = self.incumbent
            shrink = inc.covered and not inc.tried and not new_best and len(self.population) + len(weak) > 1
            if shrink:
                if not weak:
                    weakest = min(self.population, key=lambda s: contrib[s.key])
                    self._remove_species(weakest)
                    self.events.append((self.iteration, "trial", len(self.population), current))
                inc.trial_for, self._since_best = inc.key, -cfg.stop.patience
            existing = list(self.population)  # the species before lines 20-21 add one
            covered = inc.key_of(self.network_npde(), self._network())[0] <= inc.tolerance  # validation too
            added = not (covered or shrink) and self._add_species()
            if added:  # lines 20-21
                self.events.append((self.iteration, "add", len(self.population), current))
                self._consider(self.network_npde())
            if not (weak or shrink or added):  # nothing changed: every species diversifies, as printed
                for sp in existing:
                    sp.resting, sp.failed = False, 0
            for sp in existing:  # lines 18-19: diversification, of the species the change touched (awake)
                if not sp.resting:
                    sp.es.double_step()
            self._npde_by_iteration[-1] = self.network_npde()
            self._last_change = self.iteration
        return False

    def change_evaluator(self, evaluator: NPDEEvaluator, validation: NPDEEvaluator | None = None) -> None:
        """Beyond the pseudo-code, for the closed loop (Sec. VI-B): the map changed; the species keep their CMA-ES
        states, and the representatives and the incumbent are scored again on the new model."""
        self.evaluator = evaluator
        self.cache = CachedNetwork(evaluator)
        for sp in self.population:
            self.cache.set(sp.key, evaluator.density(sp.sensor(sp.es.x)))
            self.evaluations += 1
            sp.resting, sp.failed = False, 0  # every fitness changed
        current = self.network_npde()
        self._npde_by_iteration[-1] = current
        self._best_network, self.lowest = current, (current, self._placed())
        self.incumbent.rescore(evaluator, validation)

    def remove_species_of(self, sensor_type: SensorType, keep: int) -> None:
        """Keep at most `keep` species of a type (a robot of it failed): the least contributing ones go."""
        self.lowest = ()  # it may hold a robot that is gone
        mine = [sp for sp in self.population if sp.type is sensor_type]
        contrib = self.contributions()
        gone = sorted(mine, key=lambda sp: contrib[sp.key])[:max(0, len(mine) - keep)]
        for sp in gone:
            self._remove_species(sp)
            self.events.append((self.iteration, "remove", len(self.population), self.network_npde()))

    def remove_species(self, sp: Species) -> None:
        """Drop one species (its representative proved unreachable); stagnation may add a new one later."""
        self.lowest = ()  # it may hold the pose that proved unreachable
        self._remove_species(sp)
        self.events.append((self.iteration, "remove", len(self.population), self.network_npde()))

    def _consider(self, current: float) -> bool:
        """Beyond the paper's bookkeeping: every network 𝔋 scored (line 14, and after lines 16-17 and 20-21)
        may become the incumbent (`Incumbent.consider`), else a removal's network is lost to the addition."""
        if not self.incumbent.consider(current, self.population, self.contributions):
            return False
        self._since_best = min(self._since_best, 0)
        self.events.append((self.iteration, "best", len(self.population), current))
        return True

    def run(self) -> PlacementResult:
        """Until a stop rule fires (Alg. 1 line 3)."""
        self.begin()
        stopped = False
        while not stopped:
            stopped = self.step()
        return self.result()

    def result(self) -> PlacementResult:
        return PlacementResult(algorithm="cc", npde=self.best_npde, sensors=self.best_layout,
                               evaluations=self.evaluations, iterations=self.iteration,
                               wall_time_s=time.perf_counter() - self._t0, seed=self.seed, history=self.history,
                               stop_reason=self.stop_reason, events=self.events, lowest=self.lowest)
