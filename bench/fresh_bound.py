"""The suite's bound on fresh samples: `bounds3d.fleet_bound` on a scene's out-of-sample draw (seed 0, 5x as many
samples, the OUT_OF_SAMPLE stream every run is scored on) beside the suite's, which is on the optimiser's own
samples (docs/results.md, S19.1). The runs' layouts of a suite folder join the candidates, as in the suite.

    python bench/fresh_bound.py runs/suite19 warehouse
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.bounds3d import fleet_bound  # noqa: E402
from twin.outputs3d import layout_from_record  # noqa: E402
from twin.pipeline import OUT_OF_SAMPLE, OUT_OF_SAMPLE_FACTOR  # noqa: E402
from twin.pipeline3d import build_problem3d, resampled_evaluator3d  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402
from twin.suite import BOUND_TIME_LIMIT_S  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("suite", help="a suite's --out folder")
    ap.add_argument("scene", help="the scenario's name (scenarios/NAME.yaml)")
    ap.add_argument("--candidates", type=int, default=1000)
    args = ap.parse_args()
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / f"{args.scene}.yaml"), seed=0)
    records = [json.loads(p.read_text()) for p in sorted(Path(args.suite, "runs").glob(f"{args.scene}_cc_s*.json"))]
    layouts = [layout_from_record(problem, r) for r in records]
    fresh = resampled_evaluator3d(problem, seed=0, stream=OUT_OF_SAMPLE, factor=OUT_OF_SAMPLE_FACTOR)
    out = fleet_bound(dataclasses.replace(problem, evaluator=fresh), candidates=args.candidates, seed=0,
                      time_limit=BOUND_TIME_LIMIT_S, layouts=layouts)
    stored = json.loads(Path(args.suite, f"{args.scene}_bound.json").read_text())
    print(f"{args.scene}: bound {out['bound_npde']:.4f} on {fresh.region.size} fresh samples (its layout "
          f"{out['layout_npde']:.4f}); the suite's, on the optimiser's samples: {stored['bound_npde']:.4f} "
          f"(its layout {stored['layout_npde']:.4f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
