"""When an optimiser stops, and when a layout meets the target (beyond the paper's stop rule: Sec. VI-A stops
when the best did not improve over 50 iterations, Sec. VI-B also below 1 %)."""
from __future__ import annotations

import math
from dataclasses import dataclass


def covered_threshold(target: float | None, m: int) -> float:
    """The NPDE at or below which a layout counts as meeting the target t on m samples: t - 2 sqrt(t / m), twice
    the Monte-Carlo error of eq. (9) at t (the errors lie in [0, 1], so their variance is at most t); -1 without
    a target (no layout is covered)."""
    if target is None:
        return -1.0
    return max(0.0, target - 2.0 * math.sqrt(target / m))


@dataclass(frozen=True)
class StopCriteria:
    """When an optimiser stops: no improvement of the best over `patience` iterations (paper: 50 in 2D, 100 in
    3D), or `max_evaluations` candidate evaluations, or the best NPDE at or below `target_npde`."""

    patience: int = 50
    max_evaluations: int | None = None
    target_npde: float | None = None
    max_iterations: int | None = None

    def reason(self, *, since_best: int, evaluations: int, best: float, iteration: int,
               target_met: bool | None = None) -> str:
        """The rule that fires, or "". `target_met`, when given, decides the target (CC's own rule) instead of
        `best <= target_npde`."""
        if (self.target_npde is not None and best <= self.target_npde) if target_met is None else target_met:
            return "target"
        if since_best >= self.patience:
            return "no-improvement"
        if self.max_evaluations is not None and evaluations >= self.max_evaluations:
            return "budget"
        if self.max_iterations is not None and iteration >= self.max_iterations:
            return "iterations"
        return ""
