"""CC's parameters and species (Alg. 1, Sec. V-B): a (1+λ)-CMA-ES per sensor, when one rests (beyond the paper),
and `SpeciesPool`, the species 𝔓 with the network 𝔋 of their representatives that `cc.CooperativeCMA` evolves."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .apart import apart_mask, apart_start
from .cmaes import OnePlusLambdaCMA
from .cost import CachedNetwork, NPDEEvaluator, Sensor
from .result import PlacedSensor
from .species import SensorType, unit_steps
from .stop import StopCriteria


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
    """Beyond the paper: after how many failed generations in a row a species held at the floor γ (lines 12-13)
    counts as converged. A (1+λ)-CMA-ES that still searches succeeds per candidate at its target rate p_target,
    so R generations fail in a row with probability at most `false_rest` when
    R = ceil(ln(false_rest) / (λ ln(1 - p_target))): 4 for λ = 8. (On a plateau ties succeed and it walks on.)"""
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


class SpeciesPool:
    """𝔓 and 𝔋 (densities cached): species added (lines 1, 20-21), removed (lines 16-17), kept apart, woken."""

    def __init__(self, evaluator: NPDEEvaluator, sensor_types: Sequence[SensorType], config: CCConfig,
                 rng: np.random.Generator,
                 apart: Callable[[SensorType, np.ndarray, SensorType, np.ndarray], bool] | None):
        self.evaluator = evaluator
        self.types = list(sensor_types)
        self.config = config
        self.rng = rng
        self.cache = CachedNetwork(evaluator)
        self.population: list[Species] = []  # 𝔓
        self._next_key = 0
        self.evaluations = 0  # densities computed (CooperativeCMA adds the incumbent's validation ones)
        self.apart = apart  # beyond the paper: candidates keep apart from the others' representatives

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
        if params is None:  # with `apart`, a random start keeps away from the other robots
            params = apart_start(sensor_type, self.rng, [(o.type, o.representative) for o in self.population],
                                 self.apart)
        sp = Species(self._next_key, sensor_type, params, self.config, self.rng)
        self._next_key += 1
        self.population.append(sp)
        self._set_density(sp, self.evaluator.density(sp.sensor(sp.es.x)))
        self.evaluations += 1
        return True

    def _aimed_start(self, free: list[SensorType], tries: int = 3):
        """Beyond the paper: the best against 𝔋 of a few poses per free type, each facing a sample drawn in
        proportion to its error (eq. 7)."""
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
        """Beyond the paper: a candidate too close to other robots moved straight away from each (`apart.push`),
        so that species can pass each other; None if the hook cannot push or the repair does not hold."""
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
        """One sensor's density went from `old` to `new`: the resting species that see (d > 0) a sample where it
        changed below the required density start again (elsewhere eq. 9 cannot move their optimum)."""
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

    def _network(self) -> list[Sensor]:
        """𝔋: every species' representative as a sensor."""
        return [sp.sensor(sp.es.x) for sp in self.population]

    def _placed(self) -> list[PlacedSensor]:
        """𝔋 as a layout: every species' representative with its type."""
        return [PlacedSensor(sp.type, sp.representative.copy()) for sp in self.population]
