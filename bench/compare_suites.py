"""Two `twin experiment suite` folders side by side, seed by seed: per scene both medians out of sample, the
failures by each suite's own limit and by the stricter of the two (so both count against one limit), how many
seeds the second does better / worse / the same, and the median densities.

    python bench/compare_suites.py runs/before runs/after [--seeds]

`--seeds` also prints every seed's NPDE out of sample and in sample, and its densities, before → after.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.suite import SuiteJob  # noqa: E402


def suite_rows(folder: Path) -> dict:
    suite = json.loads((folder / "suite.json").read_text())
    return {s["scene"]: dict(s, algorithm=suite["algorithm"], overrides=suite["overrides"]) for s in suite["scenes"]}


def run_of(folder: Path, row: dict, seed: int) -> dict:
    """The record the suite wrote for this scene and seed (named by `SuiteJob.key`, overrides' digest and all)."""
    job = SuiteJob("", row["algorithm"], seed, row["overrides"], scene=row["scene"])
    return json.loads((folder / "runs" / f"{job.key}.json").read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--seeds", action="store_true")
    args = ap.parse_args()
    a, b = suite_rows(args.before), suite_rows(args.after)
    print("| scene | median, out of sample | failures, own limits | failures, stricter limit | better / worse / "
          "same | densities, median |")
    print("|---|---|---|---|---|---|")
    total = [0, 0, 0, 0]
    for scene in sorted(set(a) & set(b)):
        seeds = range(min(a[scene]["seeds"], b[scene]["seeds"]))  # a suite runs seeds 0 to N - 1
        runs = [(run_of(args.before, a[scene], s), run_of(args.after, b[scene], s)) for s in seeds]
        x = [r["npde_out_of_sample"] for r, _ in runs]
        y = [r["npde_out_of_sample"] for _, r in runs]
        limit = min(a[scene]["fail_above"], b[scene]["fail_above"])
        strict = (sum(v > limit for v in x), sum(v > limit for v in y))
        own = (a[scene]["failures"], b[scene]["failures"])
        better, worse = sum(q < p - 1e-9 for p, q in zip(x, y)), sum(q > p + 1e-9 for p, q in zip(x, y))
        dens = [statistics.median(r["evaluations"] for r in side) / 1e3 for side in zip(*runs)]
        total = [t + v for t, v in zip(total, own + strict)]
        print(f"| {scene} | {statistics.median(x):.4f} → {statistics.median(y):.4f} | {own[0]} → {own[1]} | "
              f"{strict[0]} → {strict[1]} (≤ {limit:.4f}) | {better} / {worse} / {len(seeds) - better - worse} | "
              f"{dens[0]:.1f}k → {dens[1]:.1f}k |")
        if args.seeds:
            for s, (p, q) in zip(seeds, runs):
                print(f"|   seed {s} | {p['npde_out_of_sample']:.4f} → {q['npde_out_of_sample']:.4f} | in sample "
                      f"{p['npde']:.4f} → {q['npde']:.4f} | | | {p['evaluations']} → {q['evaluations']} |")
    print(f"| **all** | | **{total[0]} → {total[1]}** | **{total[2]} → {total[3]}** | | |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
