"""Issue 18, item 3: how one known-map CC run's cost grows, with fitted exponents (log-log slopes).

- robots: a gallery of k paintings (the museum's, 3 m apart on one long wall), one viewer per painting, 4k
  aerial robots (the museum needs 4 per painting), k = 1, 2, 4, 8: 4-32 robots, 2000 samples in all;
- samples: the museum with m = 1000-16000;
- triangles: the warehouse, its region's rays cast among 22k-1.4M triangles (bench/scenes.py: the same
  surfaces subdivided, the collapsed building beside it); the collision checks stay on the scene's own mesh.

Each row: wall time of `run_placement3d` (CC, the swap and the polish), evaluations, robots, NPDE in sample and
on 5x as many fresh samples.

    python bench/scaling.py [robots|samples|triangles ...] [--robots 4 8 16 32] [--seeds 0 1 2 3]
        [--scenario-text "{optimiser: {rest: false}}"]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from twin.pipeline3d import build_problem3d, out_of_sample_npde3d, run_placement3d  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402

SPACING_M = 3.0  # between two paintings' centres: each needs its own robots (a Kinect sees ~2.5 m of wall)
OVERRIDE = ""  # YAML merged on every scenario (--scenario-text)
KINECT = {"focal": 531.0, "pixel_size": [1.0, 1.0], "fov_deg": [62.0, 48.0], "range": [0.5, 5.0],
          "resolution": [640, 480]}


def gallery(k: int, samples: int = 2000) -> dict:
    """A gallery scenario: k of the museum's paintings (1.7 x 1.2 m frames at 1.6 m) on the north wall of a
    (3k + 2) x 6.4 m room, each the region of its own viewer (the museum's virtual camera, 2.6 m before it),
    and 4k aerial robots with free-space bounds and starts."""
    length = SPACING_M * k + 2.0
    xs = [-length / 2 + 1.0 + SPACING_M * (i + 0.5) for i in range(k)]
    box = lambda name, size, xyz: {"name": name, "size": size, "xyz": xyz}  # noqa: E731
    boxes = [box("floor", [length + 0.4, 6.4, 0.1], [0, 0, -0.05]),
             box("wall_n", [length + 0.4, 0.2, 3.5], [0, 3.1, 1.75]), box("wall_s", [length + 0.4, 0.2, 3.5], [0, -3.1, 1.75]),
             box("wall_e", [0.2, 6.0, 3.5], [length / 2 + 0.1, 0, 1.75]),
             box("wall_w", [0.2, 6.0, 3.5], [-length / 2 - 0.1, 0, 1.75])]
    boxes += [box(f"frame_{i}", [1.7, 0.03, 1.2], [x, 2.985, 1.6]) for i, x in enumerate(xs)]
    viewers = [{"name": f"painting_{i}", "camera": {"focal": 1000.0, "pixel_size": [1.0, 1.0], "fov_deg": [35.0, 30.0]},
                "pose": {"xyz": [x, 0.36, 1.6], "look_at": [x, 2.96, 1.6]},
                "region": {"density": None, "samples": samples // k}} for i, x in enumerate(xs)]
    return {"name": f"gallery_{k}", "environment": {"boxes": boxes}, "viewers": viewers,
            "fleet": [{"type": "aerial", "count": 4 * k, "camera": KINECT, "camera_height": 0.1, "z_bounds": [0.5, 3.0],
                       "xy_bounds": "auto", "starts": "auto"}],
            "optimiser": {"algorithm": "cc", "n": 1, "patience": 100, "target_npde": 0.01}}


def overrides(extra: dict | None = None) -> str:
    """--scenario-text with `extra` merged on top, as YAML."""
    from twin.typed_yaml import merge
    return yaml.safe_dump(merge(yaml.safe_load(OVERRIDE) or {}, extra or {}))


def timed_run(problem, seed: int) -> tuple[float, object, float]:
    """Wall time, result and out-of-sample NPDE of one run."""
    t0 = time.perf_counter()
    r = run_placement3d(problem, algorithm="cc", seed=seed)
    wall = time.perf_counter() - t0
    return wall, r, out_of_sample_npde3d(problem, r.sensors).npde


def slope(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def report(what: str, xs, rows) -> None:
    for x, (wall, r, oos) in zip(xs, rows):
        print(f"{what} {x:>9,}: {wall:7.1f} s wall, {r.evaluations:7d} evaluations, {len(r.sensors):2d} robots, "
              f"NPDE {r.npde:.4f} in sample, {oos:.4f} out of sample", flush=True)
    walls, evaluations = [w for w, _, _ in rows], [r.evaluations for _, r, _ in rows]
    print(f"{what}: fitted exponents, wall time {slope(xs, walls):.2f}, evaluations {slope(xs, evaluations):.2f}, "
          f"wall time per evaluation {slope(xs, [w / e for w, e in zip(walls, evaluations)]):.2f}; "
          f"between the last two: wall time {slope(xs[-2:], walls[-2:]):.2f}, evaluations "
          f"{slope(xs[-2:], evaluations[-2:]):.2f}", flush=True)


def over_seeds(what: str, xs, runs) -> None:
    """Several seeds: per x the median wall time, evaluations and out-of-sample NPDE (and the worst NPDE), and
    the exponents of the medians."""
    at = [[rows[i] for rows in runs] for i in range(len(xs))]  # per x: (wall, result, oos) of each seed
    walls = [float(np.median([w for w, _, _ in runs_x])) for runs_x in at]
    evaluations = [float(np.median([r.evaluations for _, r, _ in runs_x])) for runs_x in at]
    oos = [float(np.median([o for _, _, o in runs_x])) for runs_x in at]
    for i, x in enumerate(xs):
        worst = max(o for _, _, o in at[i])
        print(f"{what} {x:>9,}, median of {len(runs)} seeds: {walls[i]:7.1f} s wall, {evaluations[i]:9.0f} "
              f"evaluations, NPDE out of sample {oos[i]:.4f} (worst {worst:.4f})", flush=True)
    print(f"{what}, medians: fitted exponents, wall time {slope(xs, walls):.2f}, evaluations "
          f"{slope(xs, evaluations):.2f}", flush=True)


def robots(counts, seed: int):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            path = Path(tmp) / f"gallery_{n}.yaml"
            path.write_text(yaml.safe_dump(gallery(n // 4)))
            rows.append(timed_run(build_problem3d(load_scenario(path, override_text=overrides()), seed=seed), seed))
    return list(counts), rows


def samples(ms, seed: int):
    rows = [timed_run(build_problem3d(load_scenario(ROOT / "scenarios" / "museum.yaml",
                                                    override_text=overrides({"region": {"samples": m}})),
                                      seed=seed), seed) for m in ms]
    return list(ms), rows


def triangles(targets, seed: int):
    from scenes import assembled
    from twin.placement.cost import NPDEEvaluator
    from twin.placement.visibility import EmbreeVisibility
    base = build_problem3d(load_scenario(ROOT / "scenarios" / "warehouse.yaml", override_text=overrides()), seed=seed)
    rows, counts = [], []
    for target in targets:
        V, F = (base.V, base.F) if target <= len(base.F) else assembled(base.V, base.F, target)
        region = base.evaluator.region
        ev = NPDEEvaluator(region, combination=base.evaluator.combination,
                           visibility=EmbreeVisibility(V, F, region.points_W, region.normals_W))
        counts.append(len(F))
        rows.append(timed_run(dataclasses.replace(base, evaluator=ev), seed))
    return counts, rows


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("which", nargs="*", default=["robots", "samples", "triangles"])
    ap.add_argument("--robots", type=int, nargs="+", default=[4, 8, 16, 32])
    ap.add_argument("--samples", type=int, nargs="+", default=[1000, 2000, 4000, 8000, 16000])
    ap.add_argument("--triangles", type=int, nargs="+", default=[20_000, 80_000, 300_000, 1_400_000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="several: also the medians over them")
    ap.add_argument("--scenario-text", default="", help="YAML merged on every scenario, e.g. an optimiser setting")
    args = ap.parse_args()
    OVERRIDE = args.scenario_text
    for which in args.which:
        axis = {"robots": (robots, args.robots), "samples": (samples, args.samples),
                "triangles": (triangles, args.triangles)}[which]
        runs = []
        for seed in args.seeds:
            xs, rows = axis[0](axis[1], seed)
            print(f"seed {seed}:", flush=True)
            report(which, xs, rows)
            runs.append(rows)
        if len(runs) > 1:
            over_seeds(which, xs, runs)
