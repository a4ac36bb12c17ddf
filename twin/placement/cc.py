"""The cooperative coevolution controller (CC), Alg. 1 of Sec. V-B: one (1+λ)-CMA-ES species per sensor.

The loop in `CooperativeCMA.run` follows Alg. 1 line by line (line numbers in comments). A species' fitness is
eq. (9) for the network made of its candidate and the other species' representatives; their densities are
cached (`CachedNetwork`), so one candidate costs one sensor's density.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .apart import apart_mask
from .cmaes import OnePlusLambdaCMA, success_target
from .cost import CachedNetwork, NPDEEvaluator, Sensor
from .result import PlacedSensor, PlacementResult, score_layout
from .species import SensorType, unit_steps
from .stop import StopCriteria, covered_threshold


@dataclass(frozen=True)
class CCConfig:
    """Alg. 1's parameters: the paper's 2D values (Sec. VI-A) where it gives them; σ₀ and γ in physical units,
    and the refinement step, are ours (docs/paper.md, deviations)."""

    # Physical units, (m, degrees): positions and angles of every sensor type alike (Species.unit_steps).
    sigma0: tuple[float, float] = (1.0, 45.0)  # initial step
    gamma: tuple[float, float] = (0.05, 2.0)  # anti-contraction floor (lines 12-13)
    floor: str = "std"  # γ bounds σ√C_ii ("std") or, as printed, σ²C_ii ("variance"); see BUILD_NOTES.md, "CC (Alg. 1)"
    lambda_: int = 8  # offspring per species and iteration (4 + 3 ln N for N = 4; the paper does not say)
    n_initial: int = 1  # species at line 1
    fixed_n: bool = False  # True: lines 15-21 never run
    stagnation_improvement: float = 0.025  # T_i: relative improvement required ...
    stagnation_window: float = 5.0  # ... over I = window * n iterations
    contribution_factor: float = 0.25  # T_c = factor / n (paper: 1/(4n))
    # Beyond the paper: "aimed" starts a new species (line 20) facing a sample the network covers worst,
    # drawn in proportion to its error (eq. 7); "random" is the paper's select_random.
    species_init: str = "random"
    # Beyond the paper: a species that has stopped improving rests (`rest_generations`) until a change of the
    # network touches the samples it sees; False is Alg. 1 as printed (every species, every iteration).
    rest: bool = True
    stop: StopCriteria = StopCriteria()


def rest_generations(lambda_: int, p_target: float, false_rest: float = 0.01) -> int:
    """Beyond the paper: after how many generations in a row without a better candidate a species counts as
    converged while the floor γ holds its step (lines 12-13: it cannot contract), a local optimum at the
    resolution γ. (On a plateau, where ties succeed (line 9), the step grows instead, and the species walks on.)
    A (1+λ)-CMA-ES that still searches well has each candidate succeed with its target rate p_target, so a
    generation fails with probability (1 - p_target)^λ; R generations fail in a row with probability at most
    `false_rest` when R = ceil(ln(false_rest) / (λ ln(1 - p_target))): 4 for λ = 8."""
    return max(1, math.ceil(math.log(false_rest) / (lambda_ * math.log(1.0 - p_target))))


class Species:
    """One species of Alg. 1: a sensor type and the (1+λ)-CMA-ES over its normalised parameters."""

    def __init__(self, key: int, sensor_type: SensorType, params0: np.ndarray, config: CCConfig,
                 rng: np.random.Generator):
        self.key = key
        self.type = sensor_type
        sigma0, gamma = (unit_steps(sensor_type, v) for v in (config.sigma0, config.gamma))
        self.es = OnePlusLambdaCMA(sensor_type.to_unit(params0), sigma0=sigma0, lambda_=config.lambda_,
                                   gamma=gamma, floor=config.floor, periodic=sensor_type.periodic, rng=rng)
        self.failed = 0  # generations in a row with no candidate better than the parent
        self.resting = False

    def sensor(self, unit: np.ndarray) -> Sensor:
        return Sensor(self.type.camera, self.type.X_WC(self.type.from_unit(unit)))

    @property
    def representative(self) -> np.ndarray:
        return self.type.from_unit(self.es.x)


class CooperativeCMA:
    """Alg. 1. `sensor_types` may be heterogeneous; each type's `max_count` caps how many species it has."""

    def __init__(self, evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], config: CCConfig = CCConfig(),
                 *, seed: int = 0, on_iteration: Callable[["CooperativeCMA"], None] | None = None,
                 initial_params: Sequence[tuple[SensorType, np.ndarray]] | None = None,
                 apart: Callable[[SensorType, np.ndarray, SensorType, np.ndarray], bool] | None = None,
                 validation: NPDEEvaluator | None = None):
        self.evaluator = evaluator
        # Beyond the paper: eq. (9) on samples the species never see (the same region, another draw). A layout
        # counts as meeting the target only if these samples say so too (`_key_of`): on its own samples a
        # layout is fitted to where they happen to lie (the museum: 0.0048 on them, 0.0097 on fresh ones).
        self.validation = validation
        self.types = list(sensor_types)
        self.config = config
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.cache = CachedNetwork(evaluator)
        self.population: list[Species] = []  # 𝔓
        self._next_key = 0
        self.evaluations = 0
        self.iteration = 0
        self.history: list[list[float]] = []
        self.events: list[tuple[int, str, int, float]] = []  # (iteration, what, sensors after, network NPDE)
        self.on_iteration = on_iteration
        self._rest_after = rest_generations(config.lambda_, success_target(config.lambda_))
        self._initial = initial_params
        # Beyond the paper: apart(type_a, params_a, type_b, params_b) says whether two sensors can stand there
        # together (mobile robots cannot share a place); a candidate must be apart from the other species'
        # representatives.
        self.apart = apart

    # --- species bookkeeping -------------------------------------------------------------------------------
    def _count(self, sensor_type: SensorType) -> int:
        return sum(1 for s in self.population if s.type is sensor_type)

    def _add_species(self, sensor_type: SensorType | None = None, params: np.ndarray | None = None) -> bool:
        """Alg. 1 lines 1 / 20-21: a new species, initialised at random, its random individual joins 𝔋."""
        free = [t for t in self.types if self._count(t) < t.max_count]
        if sensor_type is None and not free:
            return False
        if sensor_type is None and params is None and self.config.species_init == "aimed" and self.population:
            sensor_type, params = self._aimed_start(free)
        if sensor_type is None:
            sensor_type = free[self.rng.integers(len(free))]
        if params is None:
            params = sensor_type.sample_initial(self.rng)
            for _ in range(20):  # with `apart`, a random start keeps away from the other robots
                if self._apart_from_all(sensor_type, params):
                    break
                params = sensor_type.sample_initial(self.rng)
        sp = Species(self._next_key, sensor_type, params, self.config, self.rng)
        self._next_key += 1
        self.population.append(sp)
        self._set_density(sp, self.evaluator.density(sp.sensor(sp.es.x)))
        self.evaluations += 1
        return True

    def _aimed_start(self, free: list[SensorType], tries: int = 3):
        """Beyond the paper: a few poses of every free type, each facing a sample drawn in proportion to its
        error (eq. 7), scored against the whole network; the best one starts the new species."""
        errors = self.evaluator.per_sample_error(list(self.cache.densities.values()))
        if errors.sum() <= 0:
            return None, None
        region = self.evaluator.region
        best = (math.inf, None, None)
        for t in free:
            for _ in range(tries):
                j = self.rng.choice(len(errors), p=errors / errors.sum())
                params = t.aim(region.points_W[j], region.normals_W[j], float(region.required[j]), self.rng)
                if params is not None and not self._apart_from_all(t, params):
                    params = self._pushed_apart(t, params)  # beside the robot already there
                if params is None:
                    continue
                d = self.evaluator.density(Sensor(t.camera, t.X_WC(params)))
                self.evaluations += 1
                f = self.cache.score(-1, d)  # key -1 is no species: the candidate joins all of 𝔋
                if f < best[0]:
                    best = (f, t, params)
        return best[1], best[2]

    def _close(self, sensor_type: SensorType, params, skip: Species | None = None) -> list[Species]:
        """The other species whose representatives stand too close to a candidate (`apart`)."""
        others = [o for o in self.population if o is not skip]
        ok = apart_mask(self.apart, sensor_type, params, [(o.type, o.representative) for o in others])
        return [o for o, fine in zip(others, ok) if not fine]

    def _apart_from_all(self, sensor_type: SensorType, params, skip: Species | None = None) -> bool:
        return self.apart is None or not self._close(sensor_type, params, skip)

    def _pushed_apart(self, sensor_type: SensorType, params: np.ndarray, skip: Species | None = None
                      ) -> np.ndarray | None:
        """Beyond the paper: a candidate too close to other robots is repaired, moved straight away from each in
        turn (`apart.push`), rather than discarded; None if the hook cannot push or the repair does not hold
        (still too close, outside the box or colliding). Without it, a species could not pass another one and
        the robots of a crowded layout freeze where they first met."""
        push = getattr(self.apart, "push", None)
        if push is None:
            return None
        q = np.asarray(params, float)
        for _ in range(3):
            close = self._close(sensor_type, q, skip)
            if not close:
                break
            for o in close:
                q = push(sensor_type, q, o.type, o.representative)
        q = np.clip(q, sensor_type.lower, sensor_type.upper)  # into the box
        if sensor_type.feasible(q) and self._apart_from_all(sensor_type, q, skip=skip):
            return q
        return None

    def _remove_species(self, sp: Species) -> None:
        self.population.remove(sp)
        old = self.cache.densities[sp.key]
        self.cache.remove(sp.key)
        self._wake(old, np.zeros_like(old))

    def _set_density(self, sp: Species, density: np.ndarray) -> None:
        """A species' representative moved (or a new one came: no density before)."""
        old = self.cache.densities.get(sp.key)
        self.cache.set(sp.key, density)
        self._wake(np.zeros_like(density) if old is None else old, density)

    def _wake(self, old: np.ndarray, new: np.ndarray) -> None:
        """One sensor's density went from `old` to `new`: the resting species that see (d > 0 at) a sample where
        that can matter start again. A species' candidates differ in eq. (9) only on the samples they see, so a
        change elsewhere cannot move its optimum; nor can one where the sensor meets the required density
        before and after (eq. 7's error is 0 there whatever the others add, f_c being monotone)."""
        resting = [o for o in self.population if o.resting]
        if not resting:  # the common case, and always without `rest`: nothing to compute
            return
        changed = (old != new) & (np.minimum(old, new) < self.evaluator.region.required)
        if not changed.any():
            return
        for o in resting:
            if np.any(changed & (self.cache.densities[o.key] > 0)):
                o.resting, o.failed = False, 0

    def contributions(self) -> dict[int, float]:
        """Eq. (11) for every species' representative."""
        return self.cache.contributions()

    def network_npde(self) -> float:
        return self.cache.npde()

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
        self.best_npde, self.best_layout, self._best_key = math.inf, [], (math.inf, math.inf, math.inf)
        self._npde_by_iteration = [self.network_npde()]
        self._since_best, self._last_change, self.stop_reason = 0, 0, ""
        self._best_network = math.inf  # lowest NPDE of 𝔋 so far, feasible or not: the stop rule's "best solution"
        self._trial_for = None  # the incumbent a removal trial was last made for: one trial per incumbent

    def step(self) -> bool:
        """One pass of the main loop (lines 4-21); True when a stop rule fires (line 3)."""
        cfg = self.config
        if not self.population:  # the closed loop may have removed every species (unreachable, failed robots)
            self._add_species()
        for sp in [s for s in self.population if not s.resting]:  # line 4 (resting species wait: `rest`)
            # the parent's fitness against the current representatives of the others (a stale one would
            # break the success rule)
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
            threshold = cfg.contribution_factor / max(1, len(self.population))  # T_c = 1/(4n)
            weak = [s for s in self.population if contrib[s.key] < threshold]
            for sp in weak:
                self._remove_species(sp)  # lines 16-17: 𝔓 and 𝔋 lose the unproductive species (waking the rest)
                self.events.append((self.iteration, "remove", len(self.population), current))
            # the smaller network is scored before a species is added (it may be the best yet; then its own
            # removal trial waits for the next stagnation)
            new_best = bool(weak) and self._consider(self.network_npde())
            # Beyond the paper (with a target): once the incumbent meets the target, a stagnating network
            # tries, once per incumbent, to do with one sensor fewer: it drops its weakest species if none
            # was weak, does not grow back at once, and gets two patience windows to succeed.
            incumbent_covered = self._best_key[0] <= self.tolerance
            shrink = incumbent_covered and self._trial_for != self._best_key and not new_best and \
                len(self.population) + len(weak) > 1
            if shrink:
                if not weak:
                    weakest = min(self.population, key=lambda s: contrib[s.key])
                    self._remove_species(weakest)
                    self.events.append((self.iteration, "trial", len(self.population), current))
                self._trial_for, self._since_best = self._best_key, -cfg.stop.patience
            existing = list(self.population)  # the species before lines 20-21 add one
            covered = self._key_of(self.network_npde(), self._network())[0] \
                <= self.tolerance  # on the validation samples too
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
        """Beyond the paper's pseudo-code, for its closed loop (Sec. VI-B): the environment model changed, so the
        species go on (their CMA-ES states are kept) against new samples and occluders. The representatives
        are scored again and the incumbent is re-scored on the new model (an NPDE of the old one would not
        compare)."""
        self.evaluator, self.validation = evaluator, validation
        self.cache = CachedNetwork(evaluator)
        for sp in self.population:
            self.cache.set(sp.key, evaluator.density(sp.sensor(sp.es.x)))
            self.evaluations += 1
            sp.resting, sp.failed = False, 0  # every fitness changed
        current = self.network_npde()
        self._npde_by_iteration[-1] = current
        self._best_network = current
        if self.best_layout:
            self.best_npde = score_layout(evaluator, self.best_layout)
            self._best_key = self._key_of(self.best_npde, [s.as_sensor() for s in self.best_layout])

    def remove_species_of(self, sensor_type: SensorType, keep: int) -> None:
        """Keep at most `keep` species of a type (a robot of it failed): the least contributing ones go."""
        mine = [sp for sp in self.population if sp.type is sensor_type]
        contrib = self.contributions()
        gone = sorted(mine, key=lambda sp: contrib[sp.key])[:max(0, len(mine) - keep)]
        for sp in gone:
            self._remove_species(sp)
            self.events.append((self.iteration, "remove", len(self.population), self.network_npde()))

    def forget_incumbent(self) -> None:
        """The best layout can no longer be had (a robot failed, a goal proved unreachable): CC looks for a new
        one among the layouts it finds from now on."""
        self.best_npde, self.best_layout = math.inf, []
        self._best_key = (math.inf, math.inf, math.inf)

    def forget_incumbent_beyond(self, sensor_type: SensorType, alive: int) -> None:
        """Forget the incumbent if it needs more sensors of a type than `alive` (robots of it failed)."""
        if sum(s.sensor_type is sensor_type for s in self.best_layout) > alive:
            self.forget_incumbent()

    def remove_species(self, sp: Species) -> None:
        """Drop one species (its representative proved unreachable); stagnation may add a new one later."""
        self._remove_species(sp)
        self.events.append((self.iteration, "remove", len(self.population), self.network_npde()))

    @property
    def tolerance(self) -> float:
        """The NPDE that counts as covered (`covered_threshold` of the target `stop.target_npde` on this region's
        samples), so that fresh samples see a covered layout meet the target too; -1 without a target, and the
        paper's order holds (lowest NPDE, ties to fewer sensors)."""
        return covered_threshold(self.config.stop.target_npde, self.evaluator.region.size)

    def target_met(self) -> bool:
        """The stop at the target, beyond the paper: the incumbent is covered (`tolerance`) and it has one sensor,
        or its removal trial (one sensor fewer) has had a patience window and failed."""
        if not self.best_layout or self._best_key[0] > self.tolerance:
            return False
        return self.config.fixed_n or len(self.best_layout) == 1 or \
            (self._trial_for == self._best_key and self._since_best >= 0)

    def _key_of(self, npde_value: float, sensors: list[Sensor]) -> tuple[float, int, float]:
        """Order of layouts: NPDE clipped at the target (covered layouts tie), then fewer sensors, then NPDE. A
        layout covered on its own samples but not on the validation ones ranks after every covered layout and
        before every one that is not covered on its own samples, by its NPDE alone."""
        n, tol = len(sensors), self.tolerance
        if npde_value > tol:
            return (npde_value, n, npde_value)
        if self.validation is None:
            return (tol, n, npde_value)
        self.evaluations += n
        if self.validation.npde(sensors) <= tol:
            return (tol, n, npde_value)
        return (math.nextafter(tol, math.inf), 0, npde_value)

    def _network(self) -> list[Sensor]:
        """𝔋: every species' representative as a sensor."""
        return [sp.sensor(sp.es.x) for sp in self.population]

    def _consider(self, current: float) -> bool:
        """Beyond the paper's bookkeeping: every network 𝔋 that is scored (line 14, and after lines 16-17 and
        20-21 change it) becomes the incumbent if it is better in the order of layouts and meets (6). Recording
        only line 14's network loses the one left by a removal when a species is added in the same step."""
        if (max(current, self.tolerance), len(self.population), current) >= self._best_key:
            return False  # not better even if the validation samples agreed
        key = self._key_of(current, self._network())
        if key >= self._best_key:
            return False
        contrib = self.contributions()  # eq. (11), once per candidate best
        if not self._feasible(contrib):
            return False
        self.best_npde, self._best_key, self._since_best = current, key, min(self._since_best, 0)
        self.best_layout = self._snapshot(contrib)
        self.events.append((self.iteration, "best", len(self.population), current))
        return True

    def _feasible(self, contrib: dict[int, float]) -> bool:
        """Constraint (6) on 𝔋 when the number of sensors is free; any network when it is fixed."""
        if self.config.fixed_n:
            return True
        threshold = self.config.contribution_factor / max(1, len(self.population))
        return all(c >= threshold for c in contrib.values())

    def _snapshot(self, contrib: dict[int, float]) -> list[PlacedSensor]:
        return [PlacedSensor(sp.type, sp.representative.copy(), contrib[sp.key]) for sp in self.population]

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
                               stop_reason=self.stop_reason, events=self.events)
