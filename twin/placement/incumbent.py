"""CC's incumbent (Alg. 1): the best network 𝔋 found so far that meets (6), and the order in which layouts rank.

`CooperativeCMA` offers every network it scores to `Incumbent.consider`; the result of Alg. 1 is the incumbent.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Sequence

from .cost import NPDEEvaluator, Sensor, contribution_threshold, satisfies_contribution_constraint
from .result import PlacedSensor, score_layout
from .stop import covered_threshold

if TYPE_CHECKING:
    from .cc_species import Species
    from .species import SensorType

NO_KEY = (math.inf, math.inf, math.inf)  # ranks after every layout


class Incumbent:
    """The best layout so far, the order of layouts, the target's tolerance, the validation samples and the
    removal trial (beyond the paper: docs/paper.md). Validation densities are counted through `spend`."""

    def __init__(self, evaluator: NPDEEvaluator, validation: NPDEEvaluator | None, target_npde: float | None, *,
                 fixed_n: bool, contribution_factor: float, spend: Callable[[int], None]):
        self.evaluator = evaluator
        # Beyond the paper: a layout meets the target only if another draw of the region says so too (`key_of`):
        # it is fitted to its own samples (the museum: 0.0048 on them, 0.0097 on fresh ones).
        self.validation = validation
        self.target_npde, self.fixed_n, self.contribution_factor = target_npde, fixed_n, contribution_factor
        self.spend = spend
        self.reset()

    def reset(self) -> None:
        self.forget()
        self.trial_for = None  # the key a removal trial was last made for: one trial per incumbent

    def forget(self) -> None:
        """The best layout can no longer be had (a robot failed, a goal proved unreachable): the next feasible
        layout considered becomes the incumbent (the removal trial's marker stays)."""
        self.npde, self.layout, self.key = math.inf, [], NO_KEY

    def forget_beyond(self, sensor_type: SensorType, alive: int) -> None:
        """Forget the incumbent if it needs more sensors of a type than `alive` (robots of it failed)."""
        if sum(s.sensor_type is sensor_type for s in self.layout) > alive:
            self.forget()

    @property
    def tolerance(self) -> float:
        """The NPDE that counts as covered (`covered_threshold` of the target on this region's samples); -1
        without a target (the paper's order: lowest NPDE, ties to fewer sensors)."""
        return covered_threshold(self.target_npde, self.evaluator.region.size)

    @property
    def covered(self) -> bool:
        return self.key[0] <= self.tolerance

    @property
    def tried(self) -> bool:
        """A removal trial was made for this incumbent."""
        return self.trial_for == self.key

    def target_met(self, since_best: int) -> bool:
        """Beyond the paper: the incumbent is covered and has one sensor, or its removal trial (one sensor fewer)
        had a patience window (`since_best` >= 0) and failed."""
        if not self.layout or not self.covered:
            return False
        return self.fixed_n or len(self.layout) == 1 or (self.tried and since_best >= 0)

    def key_of(self, npde_value: float, sensors: list[Sensor]) -> tuple[float, int, float]:
        """Order of layouts: NPDE clipped at the target (covered ones tie), then fewer sensors, then NPDE. Covered
        on its own samples but not on the validation ones, a layout ranks between the two groups, by NPDE."""
        n, tol = len(sensors), self.tolerance
        if npde_value > tol:
            return (npde_value, n, npde_value)
        if self.validation is None:
            return (tol, n, npde_value)
        self.spend(n)
        if self.validation.npde(sensors) <= tol:
            return (tol, n, npde_value)
        return (math.nextafter(tol, math.inf), 0, npde_value)

    def consider(self, current: float, population: Sequence[Species],
                 contributions: Callable[[], dict[int, float]]) -> bool:
        """The network 𝔋 of `population` (NPDE `current`, eq. 9) becomes the incumbent if it is better in the
        order of layouts and meets (6); True if it did."""
        if (max(current, self.tolerance), len(population), current) >= self.key:
            return False  # not better even if the validation samples agreed
        key = self.key_of(current, [sp.sensor(sp.es.x) for sp in population])
        if key >= self.key:
            return False
        contrib = contributions()  # eq. (11), once per candidate best
        if not self._feasible(contrib, len(population)):
            return False
        self.npde, self.key = current, key
        self.layout = [PlacedSensor(sp.type, sp.representative.copy(), contrib[sp.key]) for sp in population]
        return True

    def _feasible(self, contrib: dict[int, float], n: int) -> bool:
        """Constraint (6) on 𝔋 when the number of sensors is free; any network when it is fixed."""
        if self.fixed_n:
            return True
        return satisfies_contribution_constraint(list(contrib.values()),
                                                 contribution_threshold(self.contribution_factor, n))

    def rescore(self, evaluator: NPDEEvaluator, validation: NPDEEvaluator | None) -> None:
        """The environment model changed: the incumbent is scored on the new one."""
        self.evaluator, self.validation = evaluator, validation
        if self.layout:
            self.npde = score_layout(evaluator, self.layout)
            self.key = self.key_of(self.npde, [s.as_sensor() for s in self.layout])
