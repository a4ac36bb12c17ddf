"""A suite scene's bound with constraint (6) (`placement.bounds.contribution_bound`) beside max-fusion's own.

Rebuilds the programme of `suite.scene_bound` (seed 0's samples, 1000 candidates per type and the suite's runs'
poses), then bisects on the coverage with (6)'s per-robot row (docs/results.md, section 0.1 of session 17).

    python bench/bound_with_6.py runs/suite17 warehouse
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.outputs3d import layout_from_record  # noqa: E402
from twin.pipeline3d import KeepApart, build_problem3d  # noqa: E402
from twin.placement.bounds import CandidateProgramme, contribution_bound  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402


def main(folder: str, name: str) -> None:
    folder = Path(folder)
    records = sorted((json.loads(f.read_text()) for f in (folder / "runs").glob(f"{name}_cc_s*.json")),
                     key=lambda r: r["job_key"])
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / f"{name}.yaml"), seed=0)
    pool = [(s.sensor_type, s.params) for r in records for s in layout_from_record(problem, r)]
    prog = CandidateProgramme(problem.evaluator, problem.types, np.random.default_rng([0, 11]), 1000, pool,
                              KeepApart(problem.scenario))
    known = json.loads((folder / f"{name}_bound.json").read_text())["max_fusion_bound_npde"]
    t0 = time.perf_counter()
    r = contribution_bound(prog.scores, prog.type_of, prog.counts, prog.weights, groups=prog.groups,
                           factor=problem.scenario.optimiser.contribution_factor, known=known)
    print(f"{name}: max-fusion bound {known:.4f}, with (6) {r['bound']:.4f} ({time.perf_counter() - t0:.0f} s, "
          f"{len(records)} runs' poses among {len(prog.poses)} candidates)")


if __name__ == "__main__":
    main(*sys.argv[1:3])
