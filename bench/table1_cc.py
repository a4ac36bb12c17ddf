"""CC's rows of Table I with and without a target (docs/results.md, "Table I, CC rows with the target"): for one density, seeds
0..N-1 of `scenarios/polygon2d.yaml`, the mean in-sample and out-of-sample NPDE and the number of cameras,
once with `target_npde: null` (the paper's order: lowest NPDE, ties to fewer) and once with the given target.

    python bench/table1_cc.py 300000 0.01 8
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.pipeline import build_problem, out_of_sample_npde, run_algorithm  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("density", type=float, help="px/m², e.g. 300000")
    ap.add_argument("target", help="the target to compare with no target, e.g. 0.01")
    ap.add_argument("seeds", type=int)
    a = ap.parse_args()
    for target in ("null", a.target):
        text = f"{{region: {{density: {a.density}}}, optimiser: {{target_npde: {target}}}}}"
        scenario = load_scenario(ROOT / "scenarios" / "polygon2d.yaml", override_text=text)
        f, o, n = [], [], []
        for seed in range(a.seeds):
            result = run_algorithm(build_problem(scenario, seed=seed), algorithm="cc", seed=seed)
            f.append(result.npde)
            o.append(out_of_sample_npde(scenario, result.sensors, seed=seed).npde)
            n.append(len(result.sensors))
        print(f"d {a.density:g}, target {target}: NPDE {np.mean(f):.4f} in sample, {np.mean(o):.4f} "
              f"({np.std(o):.4f}) out of sample, cameras {np.mean(n):.2f} ({np.std(n):.2f})", flush=True)


if __name__ == "__main__":
    main()
