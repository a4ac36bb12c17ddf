"""Issue 18, item 4: one sweep (`twin experiment table3`, the museum, 8 repeats of CC and Glob) on a local Ray with 1 and 2 workers, and on the local pool with --jobs 2: wall times, the speed-up
of 2 Ray workers over 1, and whether the three tables are the same (they must be: the same seeds).

    python bench/ray_sweep.py [--repeats 8] [--budget N]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.cli import main as twin  # noqa: E402


def sweep(out: Path, repeats: int, budget: int, *extra: str) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    budget_args = ["--budget", str(budget)] if budget else []
    assert twin(["experiment", "table3", str(ROOT / "scenarios" / "museum.yaml"), "--repeats", str(repeats),
                 *budget_args, "--quiet", "--bound-candidates", "100", "--out", str(out), *extra]) == 0
    rows = json.loads((out / "museum_table.json").read_text())["rows"]
    return time.perf_counter() - t0, [{k: v for k, v in r.items() if "wall_time" not in k} for r in rows]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--budget", type=int, default=0, help="evaluations per run (0: the scenario's own stop rules)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = {name: sweep(Path(tmp) / name.replace(" ", "_"), args.repeats, args.budget, *extra)
                for name, extra in [("ray 1 worker", ["--executor", "ray", "--jobs", "1"]),
                                    ("ray 2 workers", ["--executor", "ray", "--jobs", "2"]),
                                    ("local --jobs 2", ["--jobs", "2"])]}
    for name, (wall, _) in runs.items():
        print(f"table3, museum, {args.repeats} repeats, budget {args.budget}: {name} {wall:.1f} s wall")
    same = runs["ray 2 workers"][1] == runs["local --jobs 2"][1] == runs["ray 1 worker"][1]
    print(f"speed-up of 2 Ray workers over 1: {runs['ray 1 worker'][0] / runs['ray 2 workers'][0]:.2f}x "
          f"(goal >= 1.7x); same table on all three: {same}")
