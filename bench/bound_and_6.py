"""Whether a suite scene's bound is reachable under constraint (6) (docs/results.md, "Constraint (6) against the bound").

For one run of a suite folder: the no-overlap programme's own layout over the run's poses and aimed candidates
(`placement.bounds.CandidateProgramme`, HiGHS to optimality), that layout cut to (6) (the weakest robot dropped
until every one contributes T_c), then the (6)-respecting swap from it (`swap.swapped_layout`, its own candidates); each scored in sample
and out of sample, beside the run's own layout.

    python bench/bound_and_6.py runs/suite10 warehouse 0 [--candidates 1000]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.outputs3d import layout_from_record  # noqa: E402
from twin.pipeline3d import KeepApart, build_problem3d, out_of_sample_npde3d  # noqa: E402
from twin.placement.bounds import CandidateProgramme  # noqa: E402
from twin.placement.result import PlacedSensor, score_layout  # noqa: E402
from twin.placement.swap import swapped_layout  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402


def cut_to_6(evaluator, layout, factor):
    """The weakest robot dropped until every one contributes at least factor / n (eq. 6)."""
    layout = list(layout)
    while len(layout) > 1:
        score_layout(evaluator, layout)
        weakest = min(layout, key=lambda s: s.contribution)
        if weakest.contribution >= factor / len(layout):
            break
        layout = [s for s in layout if s is not weakest]
    return layout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("suite")
    ap.add_argument("scene")
    ap.add_argument("seed", type=int)
    ap.add_argument("--candidates", type=int, default=1000)
    a = ap.parse_args()
    record = json.loads(next((Path(a.suite) / "runs").glob(f"{a.scene}_cc_s{a.seed}*.json")).read_text())
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / f"{a.scene}.yaml"), seed=a.seed)
    ev, apart, factor = problem.evaluator, KeepApart(problem.scenario), problem.scenario.optimiser.contribution_factor
    run = layout_from_record(problem, record)
    programme = CandidateProgramme(ev, problem.types, np.random.default_rng([a.seed, 11]), a.candidates,
                                   [(s.sensor_type, s.params) for s in run], apart)
    chosen = [PlacedSensor(t, q) for t, q in programme.solve(integer=True, time_limit=600)["chosen"]]
    cut = cut_to_6(ev, chosen, factor)
    swapped, _, _ = swapped_layout(ev, cut, problem.types, rng=np.random.default_rng([a.seed, 23]), apart=apart,
                                   per_type=a.candidates, contribution_factor=factor)
    for name, layout in (("run", run), ("programme", chosen), ("cut to (6)", cut), ("+ swap", swapped)):
        print(f"{a.scene} seed {a.seed} {name}: {len(layout)} robots, NPDE {score_layout(ev, layout):.4f} in "
              f"sample, {out_of_sample_npde3d(problem, layout).npde:.4f} out of sample")


if __name__ == "__main__":
    main()
