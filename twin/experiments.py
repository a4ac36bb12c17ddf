"""The sweep every experiment runs on: seeded jobs, `run_jobs`, and the statistics of their run records.

Each run is an independent `Job` (the 2D run; `experiments3d.Job3D` the 3D one); its record is written to
DIR/runs/<key>.json the moment it finishes, so an interrupted experiment resumes where it stopped. Aggregation
reads only those files. An executor without our disk (`ships_files`) gets each job with its scenario's files.

The tables' main figure is the out-of-sample NPDE (`npde_out_of_sample`: each layout scored on 5x as many
fresh samples, `pipeline.out_of_sample_npde`), with the in-sample one (`npde`, the optimiser's own samples)
beside it; the paper's numbers and the Wilcoxon test are compared with the out-of-sample figure. A run record
written before that field existed is re-scored when the experiment resumes (the same function, seed and
factor a new run uses, on the record's layout), written back and marked `out_of_sample_rescored`.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from .executor import Executor
from .pipeline import build_problem, out_of_sample_npde, result_record, run_algorithm, write_json
from .placement.result import PlacedSensor
from .scenario import load_scenario
from .shipping import pack_scenario, unpack
from .typed_yaml import merge


@dataclass(frozen=True)
class Job:
    """One seeded run: everything a worker (local process or cluster node) needs, as plain values."""

    scenario: str  # path of the scenario file
    algorithm: str  # cc | glob | dgc | greedy
    density: float  # required density, px/m²
    seed: int
    n: int | None = None  # number of sensors (cc: at the start; glob/dgc: fixed)
    fixed_n: bool = False
    overrides: str = ""  # YAML merged on top of the scenario

    @property
    def key(self) -> str:
        n = "free" if self.n is None or (self.algorithm == "cc" and not self.fixed_n) else f"n{self.n}"
        return f"{self.algorithm}_d{self.density / 1e6:g}_{n}_s{self.seed}"


def job_scenario(job: Job):
    extra = {"region": {"density": job.density}, "optimiser": {"fixed_n": job.fixed_n}}
    if job.overrides:
        extra = merge(yaml.safe_load(job.overrides) or {}, extra)
    return load_scenario(job.scenario, override_text=yaml.safe_dump(extra))


def run_job(job: Job) -> dict:
    """Run one job from scratch (loads its scenario itself, so it can run anywhere)."""
    scenario = job_scenario(job)
    problem = build_problem(scenario, seed=job.seed)
    result = run_algorithm(problem, algorithm=job.algorithm, seed=job.seed, n=job.n)
    rec = result_record(problem, result)
    rec["job"] = {"algorithm": job.algorithm, "density": job.density, "seed": job.seed, "n": job.n,
                  "fixed_n": job.fixed_n, "overrides": job.overrides}
    return rec


def rescore_job(job: Job, rec: dict) -> dict:
    """The out-of-sample fields of a 2D run record that lacks them, as the run would have written them."""
    scenario = job_scenario(job)
    return out_of_sample_npde(scenario, sensors_of(build_problem(scenario, seed=job.seed), rec),
                              seed=job.seed).to_json()



@dataclass(frozen=True)
class Shipped:
    """A job with its scenario's files (`shipping.pack_scenario`), for a worker that does not share our disk."""

    job: object
    files: dict


def run_shipped(fn, shipped: Shipped) -> dict:
    """`fn(job)` on a worker: the scenario's files unpacked in a temporary folder, the job pointed at them."""
    with tempfile.TemporaryDirectory(prefix="twin-job-") as folder:
        scenario = unpack(shipped.files, folder)
        return fn(dataclasses.replace(shipped.job, scenario=str(scenario)))


def run_jobs(jobs: list, out: Path, *, executor: Executor, quiet: bool, desc: str, fn=None,
             rescore=None) -> dict[str, dict]:
    """Run (with `fn`, default `run_job`) the jobs not yet on disk; return every job's record by key. A record
    on disk without `npde_out_of_sample` (written before it existed) gets the fields `rescore(job, record)`
    (default `rescore_job`) gives, and is written back marked `out_of_sample_rescored`."""
    fn = fn or run_job
    rescore = rescore or rescore_job
    runs = out / "runs"
    records, todo = {}, []
    for job in jobs:
        f = runs / f"{job.key}.json"
        if f.exists():
            records[job.key] = json.loads(f.read_text())
        else:
            todo.append(job)
    if getattr(executor, "ships_files", False):  # no shared disk: each job carries its scenario's files
        packs = {path: pack_scenario(path) for path in {job.scenario for job in todo}}  # each file read once
        shipped = [Shipped(job, packs[job.scenario]) for job in todo]
        finished = ((s.job, rec) for s, rec in executor.map_unordered(functools.partial(run_shipped, fn), shipped))
    else:
        finished = executor.map_unordered(fn, todo)
    with tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc, disable=quiet, unit="run") as bar:
        for job, rec in finished:
            write_json(runs / f"{job.key}.json", rec)
            records[job.key] = rec
            bar.update(1)
    for job in jobs:  # after the pool: re-scoring may build a Drake diagram in this process
        rec = records[job.key]
        if "npde_out_of_sample" not in rec:
            rec.update(rescore(job, rec), out_of_sample_rescored=True)
            write_json(runs / f"{job.key}.json", rec)
    return records


def npde_stats(records: list[dict]) -> dict:
    """Mean and std of the out-of-sample NPDE (the main figure) and of the in-sample one."""
    oos = np.array([r["npde_out_of_sample"] for r in records])
    npde = np.array([r["npde"] for r in records])
    return {"npde_out_of_sample_mean": float(oos.mean()), "npde_out_of_sample_std": float(oos.std()),
            "npde_mean": float(npde.mean()), "npde_std": float(npde.std()),
            "samples_out_of_sample": int(records[0]["samples_out_of_sample"])}


def summarise(records: list[dict]) -> dict:
    sensors = np.array([len(r["sensors"]) for r in records])
    app = np.array([r["area_per_pixel"] for r in records])
    return {**npde_stats(records), "sensors_mean": float(sensors.mean()),
            "sensors_std": float(sensors.std()), "area_per_pixel_mean": float(app.mean()),
            "wall_time_s_mean": float(np.mean([r["wall_time_s"] for r in records])), "repeats": len(records)}


def median_record(records: list[dict]) -> dict:
    """The run of median out-of-sample NPDE."""
    order = sorted(records, key=lambda r: r["npde_out_of_sample"])
    return order[(len(order) - 1) // 2]


def sensors_of(problem, record: dict) -> list[PlacedSensor]:
    t = problem.sensor_type
    return [PlacedSensor(t, np.array([s["params"][k] for k in t.names]), s["contribution"])
            for s in record["sensors"]]


def median_panel(scenario_path: str, records: list[dict], overrides: str, title) -> tuple:
    """A layout figure's panel of the median run (`median_record`): its problem, its sensors and `title(record)`."""
    rec = median_record(records)
    problem = problem_for(scenario_path, rec, overrides)
    return problem, sensors_of(problem, rec), title(rec)


def problem_for(scenario_path: str, record: dict, overrides: str = ""):
    extra = {"region": {"density": record["density"]}}
    if overrides:
        extra = merge(yaml.safe_load(overrides) or {}, extra)
    return build_problem(load_scenario(scenario_path, override_text=yaml.safe_dump(extra)),
                         seed=record["job"]["seed"])
