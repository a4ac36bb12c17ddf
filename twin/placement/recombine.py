"""Beyond the paper: recombination of CC runs (the islands of `cc.IslandCC`).

Each run of Alg. 1 finds some good poses and settles with a few poor ones. The poses every run's species hold
(and those of their incumbents) go into a pool with poses aimed at the region; the integer programme of
`bounds.no_overlap_bound` picks the fleet of them that covers most (overlaps counted as additive, robots kept
apart); constraint (6) then drops robots that contribute too little (eq. 11). A fresh run of Alg. 1 starts from
that fleet and refines it continuously.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .bounds import CandidateProgramme
from .cost import NPDEEvaluator
from .result import PlacedSensor, score_layout


def satisfy_contribution_constraint(evaluator: NPDEEvaluator, layout: list[PlacedSensor],
                                    factor: float = 0.25) -> list[PlacedSensor]:
    """Constraint (6) by removal: while the least contributing sensor's relative contribution (eq. 11) is below
    T_c = factor / n, it goes. Contributions are recomputed after each removal."""
    layout = list(layout)
    while layout:
        score_layout(evaluator, layout)  # sets every sensor's contribution
        weakest = min(layout, key=lambda s: s.contribution)
        if weakest.contribution >= factor / len(layout) or len(layout) == 1:
            break
        layout = [s for s in layout if s is not weakest]
    return layout


def recombined_layout(evaluator: NPDEEvaluator, sensor_types: Sequence, pool, *, rng: np.random.Generator,
                      per_type: int = 300, apart=None, contribution_factor: float = 0.25,
                      time_limit: float = 600.0) -> tuple[list[PlacedSensor], int]:
    """The best fleet of the `pool` ((type, params) pairs) and `per_type` aimed candidates per type, within each
    type's `max_count`, as the no-overlap programme chooses it (to HiGHS's 0.1 % gap; `time_limit` s is only a
    safety net: a wall-clock stop depends on the machine's load, and a seeded run must repeat; the building's
    programmes take 2-15 s, at the root node). `apart` (CC's hook, optional) gives the programme its groups
    (`conflict_groups`) and keeps the chosen robots apart (`kept_apart`); then constraint (6). Returns (layout,
    density evaluations spent)."""
    programme = CandidateProgramme(evaluator, sensor_types, rng, per_type, pool, apart)
    out = programme.solve(time_limit=time_limit)
    layout = [PlacedSensor(t, np.asarray(q, float).copy()) for t, q in out["chosen"]]
    if apart is not None:
        layout = kept_apart(evaluator, layout, apart)
    return satisfy_contribution_constraint(evaluator, layout, contribution_factor), programme.spent


def kept_apart(evaluator: NPDEEvaluator, layout: list[PlacedSensor], apart) -> list[PlacedSensor]:
    """The programme's groups miss some close pairs: sensors are taken in order of contribution (eq. 11); one
    too close to those already taken is pushed away (`apart.push`, as CC repairs its candidates) if it then fits
    and keeps apart, else dropped."""
    if layout:
        score_layout(evaluator, layout)
    push = getattr(apart, "push", None)
    kept: list[PlacedSensor] = []
    for s in sorted(layout, key=lambda s: -s.contribution):
        q = s.params
        close = [o for o in kept if not apart(s.sensor_type, q, o.sensor_type, o.params)]
        if close and push is not None:
            for o in close:
                q = push(s.sensor_type, q, o.sensor_type, o.params)
            q = np.clip(q, s.sensor_type.lower, s.sensor_type.upper)
            if not s.sensor_type.feasible(q):
                continue
        if all(apart(s.sensor_type, q, o.sensor_type, o.params) for o in kept):
            kept.append(PlacedSensor(s.sensor_type, q))
    return kept
