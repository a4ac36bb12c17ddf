"""The robustness suite (`twin experiment suite DIR --seeds N`): every 3D scenario of a folder, known map, N seeds.

A change to the optimiser is judged on the whole suite, never on one scene (the habit of COCO/BBOB). Per scene the
suite reports what a user gets: the median and worst out-of-sample NPDE, the fleet's bound over real footprints
(`bounds3d.fleet_bound`: the larger of the no-overlap and max-fusion bounds, the CC layouts' poses among its candidates) and the ratio to it, the
failures, and the cost (densities evaluated, wall time). Runs are `experiments3d.Job3D`s on the executor
interface, written one file each as they finish, so an interrupted suite resumes.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .executor import Executor, LocalExecutor
from .experiments import run_jobs
from .experiments3d import Job3D, run_job3d
from .pipeline import write_json
from .scenario import Scenario3d, load_scenario
from .typed_yaml import ConfigError

# A run fails when its out-of-sample NPDE exceeds max(FAIL_FLOOR, FAIL_RATIO x the fleet's bound) (issue 15):
# 1.5x is the paper's own margin to the limit (Sec. VI-B), and 0.02 the paper's 3D figures' scale (0.0077 to
# 0.206), under which a scene whose bound is 0 still passes.
FAIL_FLOOR, FAIL_RATIO = 0.02, 1.5
# HiGHS's limit on each scene's no-overlap programme: past it the dual bound is reported (still a lower bound);
# scenes one robot covers have a bound of 0 that HiGHS is slow to prove
BOUND_TIME_LIMIT_S = 60.0
# What `fleet_bound` computes, stored with each scene's bound: a cached bound of another version is solved again
BOUND_VERSION = 2  # 2: the larger of the no-overlap and max-fusion bounds


@dataclass(frozen=True)
class SuiteJob(Job3D):
    """A Job3D whose key names its scene, so that every scene's runs share one folder."""

    scene: str = ""

    @property
    def key(self) -> str:
        """Scene, algorithm, seed, and the overrides' digest: a suite resumed with other overrides runs again."""
        tag = f"_{hashlib.sha1(self.overrides.encode()).hexdigest()[:8]}" if self.overrides else ""
        return f"{self.scene}_{self.algorithm}_s{self.seed}{tag}"


def suite_scenarios(folder: Path) -> tuple[list[tuple[str, Path]], list[Path]]:
    """(name, path) of every 3D scenario in `folder` (sorted by file name), and the 2D files left out."""
    scenes, skipped = [], []
    for path in sorted(Path(folder).glob("*.yaml")):
        s = load_scenario(path)
        if not isinstance(s, Scenario3d):
            skipped.append(path)
            continue
        twin = next((p for name, p in scenes if name == s.name), None)
        if twin is not None:  # the runs are filed by name
            raise ConfigError(path, "name", f"{s.name!r} is also the name of {twin}; every scene needs its own")
        scenes.append((s.name, path))
    return scenes, skipped


def scene_bound(path: Path, records: list[dict], *, out: Path, overrides: str, candidates: int) -> dict:
    """`fleet_bound` on the scenario's seed-0 samples with the runs' layouts among the candidates; kept in
    out/<scene>_bound.json for the same runs, so a resumed suite does not solve the programme again."""
    from .bounds3d import fleet_bound
    from .outputs3d import layout_from_record
    from .pipeline3d import build_problem3d
    keys = sorted(r["job_key"] for r in records)  # a key holds the overrides' digest
    poses = [[s["params"] for s in r["sensors"]] for r in sorted(records, key=lambda r: r["job_key"])]
    cache = out / f"{records[0]['scenario']}_bound.json"
    if cache.exists():
        stored = json.loads(cache.read_text())
        if stored.get("runs") == keys and stored.get("candidates_per_type") == candidates and \
                stored.get("poses") == poses and stored.get("version") == BOUND_VERSION:  # the same runs' layouts among the candidates
            return stored
    problem = build_problem3d(load_scenario(path, override_text=overrides or None), seed=0)
    bound = fleet_bound(problem, candidates=candidates, seed=0, time_limit=BOUND_TIME_LIMIT_S,
                        layouts=[layout_from_record(problem, r) for r in records])
    bound.update(runs=keys, candidates_per_type=candidates, poses=poses, version=BOUND_VERSION)
    write_json(cache, bound)
    return bound


def scene_row(name: str, records: list[dict], bound: dict) -> dict:
    """One scene's line of the suite (figures out of sample; the in-sample median beside them)."""
    oos = np.array([r["npde_out_of_sample"] for r in records])
    limit = max(FAIL_FLOOR, FAIL_RATIO * bound["bound_npde"])
    return {"scene": name, "seeds": len(records),
            "npde_out_of_sample_median": float(np.median(oos)), "npde_out_of_sample_worst": float(oos.max()),
            "npde_median": float(np.median([r["npde"] for r in records])),
            "bound_npde": bound["bound_npde"], "bound_optimal": bound["optimal"],
            "bound_layout_npde": bound.get("layout_npde"),
            "bound_meets_6": bound.get("layout_meets_6"),
            "ratio_median": float(np.median(oos) / bound["bound_npde"]) if bound["bound_npde"] > 0 else None,
            "fail_above": limit, "failures": int((oos > limit).sum()),
            "failed_seeds": [int(r["job"]["seed"]) for r, f in zip(records, oos) if f > limit],
            "robots_median": float(np.median([len(r["sensors"]) for r in records])),
            "evaluations_median": float(np.median([r["evaluations"] for r in records])),
            "wall_time_s_median": float(np.median([r["wall_time_s"] for r in records]))}


def experiment_suite(folder, *, seeds: int, out: Path, executor: Executor | None = None, quiet: bool = False,
                     overrides: str = "", bound_candidates: int = 1000, algorithm: str = "cc") -> dict:
    """Run every 3D scenario of `folder` for seeds 0..seeds-1 on the known map; write suite.json and suite.md."""
    executor = executor or LocalExecutor()
    out = Path(out)
    scenes, skipped = suite_scenarios(Path(folder))
    if not scenes:
        raise ValueError(f"{folder}: no 3D scenario (*.yaml with an `environment`) to run")
    jobs = [SuiteJob(str(path), algorithm, s, overrides, scene=name) for name, path in scenes for s in range(seeds)]

    records = run_jobs(jobs, out, executor=executor, quiet=quiet, desc="suite", fn=_run_suite_job)
    rows = []
    for name, path in scenes:
        recs = [records[j.key] for j in jobs if j.scene == name]
        bound = scene_bound(path, recs, out=out, overrides=overrides, candidates=bound_candidates)
        rows.append(scene_row(name, recs, bound))
    suite = {"folder": str(folder), "seeds": seeds, "algorithm": algorithm, "overrides": overrides,
             "fail_rule": f"NPDE out of sample > max({FAIL_FLOOR}, {FAIL_RATIO} x bound)",
             "failures": sum(r["failures"] for r in rows), "scenes": rows,
             "skipped_2d": [str(p) for p in skipped]}
    write_json(out / "suite.json", suite)
    (out / "suite.md").write_text(suite_markdown(suite))
    return suite


def _run_suite_job(job: SuiteJob) -> dict:
    """A suite run (module level, so a process pool can send it); the record remembers its key."""
    return {**run_job3d(job), "job_key": job.key}


def suite_markdown(suite: dict) -> str:
    lines = [f"# Suite: {suite['folder']}, {suite['seeds']} seeds per scene, known map, {suite['algorithm']}",
             "", f"NPDE out of sample (fresh samples, 5x as many). A run fails when {suite['fail_rule']}. "
             f"Failures: **{suite['failures']}**. The bound is in sample, over candidate poses (the runs' among "
             "them); \"gap\": the best layout the bound's programmes found does not reach it (that layout's NPDE "
             "is given). The programmes have no constraint (6): where that layout breaks (6), a layout that meets "
             "it, as CC's does, may not reach the bound.", "",
             "| scene | median | worst | in-sample median | bound | median / bound | failures | robots | "
             "densities | wall s |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in suite["scenes"]:
        ratio = "-" if r["ratio_median"] is None else f"{r['ratio_median']:.2f}x"
        gap = r.get("bound_layout_npde")
        bound = f"{r['bound_npde']:.4f}" + ("" if r["bound_optimal"] or gap is None else f" (gap: {gap:.4f})") + \
            (" (its layout breaks (6))" if r.get("bound_meets_6") is False else "")
        lines.append(f"| {r['scene']} | {r['npde_out_of_sample_median']:.4f} | {r['npde_out_of_sample_worst']:.4f} | "
                     f"{r['npde_median']:.4f} | {bound} | {ratio} | {r['failures']}/{r['seeds']} | "
                     f"{r['robots_median']:g} | {r['evaluations_median']:.0f} | {r['wall_time_s_median']:.0f} |")
    if suite["skipped_2d"]:
        lines += ["", "2D scenarios left out (`twin experiment table1` runs them): " + ", ".join(suite["skipped_2d"])]
    return "\n".join(lines) + "\n"
