"""The fleet's physical limit on a 3D problem (Sec. VI-B), what the suite, the 3D tables and `twin check` hold CC's
layouts against: `fleet_limit` from the best single robot of each type, `fleet_bound` over the real footprints
(`placement.bounds`). Computed on top of a problem, never part of a run.
"""
from __future__ import annotations

import math

import numpy as np

from .pipeline3d import KeepApart, Problem3D
from .placement.cc import CooperativeCMA
from .placement.cost import contribution_threshold, satisfies_contribution_constraint
from .placement.result import PlacedSensor, score_layout


def fleet_limit(problem: Problem3D, *, seed: int = 0, restarts: int = 3) -> dict:
    """The physical limit of the fleet: the NPDE it would reach if every robot covered as much of the region as
    the best single robot of its type can, without overlap: max(0, 1 - Σ_type count x c_type), with c_type the
    best single-robot coverage 1 - NPDE found by CC with one species of that type (`restarts` seeds)."""
    from .placement.cc import CCConfig
    from .placement.stop import StopCriteria
    best = {}
    for t in problem.types:
        covers = []
        for k in range(restarts):
            cfg = CCConfig(n_initial=1, fixed_n=True, stop=StopCriteria(patience=40))
            cc = CooperativeCMA(problem.evaluator, [t], cfg, seed=seed + k,
                                initial_params=[(t, t.sample_initial(np.random.default_rng([seed, k])))])
            covers.append(1.0 - cc.run().npde)
        best[t.name] = max(covers)
    total = sum(best[t.name] * t.max_count for t in problem.types)
    return {"single_robot_coverage": best, "limit_npde": max(0.0, 1.0 - total)}


def fleet_bound(problem: Problem3D, *, candidates: int = 1000, seed: int = 0, layouts=(), integer: bool = True,
                time_limit: float = 120.0, spread: float = 0.0) -> dict:
    """Sec. VI-B's physical limit over the fleet's real footprints: a lower bound on the NPDE of every layout of
    `candidates` poses per robot type (`candidate_poses`) whose robots keep apart (`KeepApart.conflict_groups`;
    close pairs the groups miss are allowed, so the bound only gets lower). The poses of `layouts` (lists of
    PlacedSensor, e.g. CC's results) join the candidates, so the bound is below each of those layouts on this
    region. It bounds layouts made of these candidates, not every pose: the richer the candidates, the closer it
    is to the true limit (`spread`, rad: the aimed ones look from up to that far off their sample's normal).

    Two bounds, the larger reported: `placement.bounds.no_overlap_bound` (overlapping footprints add up; valid for
    any f_c) and, when f_c = max (eq. 8), `max_fusion_bound` (a sample counts its best robot only). Neither has
    constraint (6): where the best layout found breaks (6) (`layout_meets_6` false: one of its robots contributes
    less than T_c), a layout that meets (6), as CC's, may not reach the bound.

    Returns `bound_npde`, `no_overlap_bound_npde`, `max_fusion_bound_npde` (None under a p-norm), `lp_bound_npde`
    (the no-overlap relaxation, for comparison), `layout` and `layout_npde` (the best of the programmes' own
    layouts, by eq. 9 with the scenario's f_c), `layout_apart`, `layout_meets_6`, `optimal` (that layout
    reaches the bound to 1e-3: the bound is the optimum over these candidates) and the candidates' counts."""
    from .placement.bounds import CandidateProgramme
    from .placement.apart import close_pairs
    apart = KeepApart(problem.scenario)
    pool = [(s.sensor_type, s.params) for layout in layouts for s in layout]
    programme = CandidateProgramme(problem.evaluator, problem.types, np.random.default_rng([seed, 11]), candidates,
                                   pool, apart, spread=spread)
    lp = programme.solve(integer=False)
    solved = [programme.solve(integer=True, time_limit=time_limit) if integer else lp]
    if math.isinf(problem.evaluator.combination.p):
        solved.append(programme.solve_max_fusion())
    layouts_found = [[PlacedSensor(t, q) for t, q in out["chosen"]] for out in solved]
    # scoring a layout sets its robots' contributions (eq. 11), which (6) below reads
    scores = [score_layout(problem.evaluator, layout) if layout else 1.0 for layout in layouts_found]
    best = int(np.argmin(scores))
    layout, chosen = layouts_found[best], solved[best]["chosen"]
    bound = max(out["bound"] for out in solved)
    o = problem.scenario.optimiser
    t_c = contribution_threshold(o.contribution_factor, len(layout))
    return {"bound_npde": bound, "no_overlap_bound_npde": solved[0]["bound"],
            "max_fusion_bound_npde": solved[1]["bound"] if len(solved) > 1 else None,
            "lp_bound_npde": lp["bound"], "optimal": scores[best] - bound <= 1e-3,
            "layout_npde": scores[best],
            "layout_meets_6": None if o.fixed_n else  # a fixed n has no (6)
            satisfies_contribution_constraint([s.contribution for s in layout], t_c),
            "layout_apart": close_pairs([t for t, _ in chosen], [q for _, q in chosen], apart) == 0,
            "layout": [(t.name, [round(float(v), 4) for v in q]) for t, q in chosen],
            "candidates": len(programme.poses), "keep_apart_groups": len(programme.groups)}
