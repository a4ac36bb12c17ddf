"""Each viewer's share of a layout (several viewers, eq. 9 per viewer): for every run record given, the NPDE out of
sample of each viewer's own samples and how many robots see each viewer most.

    python bench/per_viewer.py scenarios/warehouse_two_views.yaml runs/suite22/runs/warehouse_two_views_cc_s*.json

The fresh samples are those of the record's `npde_out_of_sample` (the seed's OUT_OF_SAMPLE stream, 5x as many), so
the viewers' NPDE, weighted as the scenario weighs them, give that figure back.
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
from twin.pipeline import OUT_OF_SAMPLE, OUT_OF_SAMPLE_FACTOR  # noqa: E402
from twin.pipeline3d import build_problem3d, resampled_evaluator3d  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("records", type=Path, nargs="+")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    names = [v.name for v in scenario.viewers]
    print("| record | robots | NPDE out of sample | " + " | ".join(f"{n}: NPDE, robots" for n in names) + " |")
    print("|---|---|---|" + "---|" * len(names))
    for path in args.records:
        rec = json.loads(path.read_text())
        problem = build_problem3d(scenario, seed=rec["seed"])
        ev = resampled_evaluator3d(problem, seed=rec["seed"], stream=OUT_OF_SAMPLE, factor=OUT_OF_SAMPLE_FACTOR)
        densities = [ev.density(s.as_sensor()) for s in layout_from_record(problem, rec)]
        err, viewer = ev.per_sample_error(densities), ev.region.viewer
        serves = [int(np.argmax([np.count_nonzero(d[viewer == k]) for k in range(len(names))])) for d in densities
                  if d.max() > 0]  # the viewer each robot sees most of
        cells = [f"{np.average(err[viewer == k]):.4f}, {serves.count(k)}" for k in range(len(names))]
        print(f"| {path.name} | {len(densities)} | {rec['npde_out_of_sample']:.4f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
