"""The 2D experiments of Sec. VI-A: Fig. 2-3 (n = 5, d = 0.3 Mpx/m²) and Table I (free n, three densities).

Each run is an independent `Job`; its record is written to DIR/runs/<key>.json the moment it finishes, so an
interrupted experiment resumes where it stopped. Aggregation reads only those files.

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
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from .executor import Executor, LocalExecutor
from .figures import convergence_panels_png, convergence_png, distributions_png, layouts_png
from .pipeline import build_problem, out_of_sample_npde, result_record, run_algorithm, write_json
from .placement.result import PlacedSensor
from .scenario import load_scenario
from .shipping import pack_scenario, unpack
from .typed_yaml import merge

# Table I of the paper: density -> algorithm -> (NPDE mean, NPDE std, sensors mean, sensors std)
PAPER_TABLE1 = {
    0.15e6: {"cc": (0.0046, 0.0141, 3.60, 0.49), "dgc": (0.1316, 0.0852, 4, 0), "glob": (0.0037, 0.0086, 4, 0)},
    0.3e6: {"cc": (0.0178, 0.0323, 5.28, 0.66), "dgc": (0.1566, 0.0798, 6, 0), "glob": (0.1432, 0.0106, 6, 0)},
    0.5e6: {"cc": (0.0234, 0.0274, 7.56, 1.02), "dgc": (0.2086, 0.0637, 8, 0), "glob": (0.0499, 0.0270, 8, 0)},
}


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


def problem_for(scenario_path: str, record: dict, overrides: str = ""):
    extra = {"region": {"density": record["density"]}}
    if overrides:
        extra = merge(yaml.safe_load(overrides) or {}, extra)
    return build_problem(load_scenario(scenario_path, override_text=yaml.safe_dump(extra)),
                         seed=record["job"]["seed"])


def experiment_fig3(scenario: str, *, repeats: int, out: Path, seed: int = 0, n: int = 5, density: float = 0.3e6,
                    executor: Executor | None = None, quiet: bool = False, overrides: str = "") -> dict:
    """Fig. 2-3: CC (fixed n), Glob and DGC, n = 5, d = 0.3 Mpx/m²: NPDE and area-per-pixel distributions."""
    executor = executor or LocalExecutor()
    algos = ("cc", "glob", "dgc")
    jobs = [Job(scenario, a, density, seed + r, n=n, fixed_n=True, overrides=overrides)
            for a in algos for r in range(repeats)]
    records = run_jobs(jobs, out, executor=executor, quiet=quiet, desc="fig3")
    by_algo = {a: [records[j.key] for j in jobs if j.algorithm == a] for a in algos}
    summary = {"density": density, "n": n, "rows": [{"algorithm": a, **summarise(rs)} for a, rs in by_algo.items()],
               "runs": {a: [j.key for j in jobs if j.algorithm == a] for a in algos}}
    write_json(out / "fig3.json", summary)
    distributions_png(out / "fig3.png", {
        "NPDE out of sample (eq. 9)": {a: [r["npde_out_of_sample"] for r in rs] for a, rs in by_algo.items()},
        "NPDE in sample": {a: [r["npde"] for r in rs] for a, rs in by_algo.items()},
        "area per pixel H of [10]": {a: [r["area_per_pixel"] for r in rs] for a, rs in by_algo.items()}},
        title=f"{repeats} runs, n = {n}, d = {density / 1e6:g} Mpx/m²")
    panels = []
    for a, rs in by_algo.items():
        rec = median_record(rs)
        problem = problem_for(scenario, rec, overrides)
        panels.append((problem, sensors_of(problem, rec),
                       f"{a.upper()} median: NPDE {rec['npde_out_of_sample']:.4f} out of sample "
                       f"({rec['npde']:.4f} in), H {rec['area_per_pixel']:.3g}"))
    layouts_png(out / "fig2.png", panels)
    return summary


def experiment_table1(scenario: str, *, repeats: int, densities: list[float], out: Path, seed: int = 0,
                      executor: Executor | None = None, quiet: bool = False, overrides: str = "") -> dict:
    """Table I: CC with a free number of sensors; DGC and Glob with n = ⌈mean CC sensors⌉ at each density (the
    paper rounds up the number CC found; the table states the n given, `n_given`); greedy NBV. Also writes
    convergence.png, CC's and Glob's NPDE against evaluations (single-sensor densities) at each density."""
    executor = executor or LocalExecutor()
    cc_jobs = [Job(scenario, "cc", d, seed + r, overrides=overrides) for d in densities for r in range(repeats)]
    records = run_jobs(cc_jobs, out, executor=executor, quiet=quiet, desc="table1 cc")
    n_by_density = {}
    for d in densities:
        cc = [records[j.key] for j in cc_jobs if j.density == d]
        n_by_density[d] = max(1, math.ceil(np.mean([len(r["sensors"]) for r in cc]) - 1e-9))
    other = [Job(scenario, a, d, seed + r, n=n_by_density[d] if a != "greedy" else None, overrides=overrides)
             for d in densities for a in ("dgc", "glob", "greedy") for r in range(repeats)]
    records.update(run_jobs(other, out, executor=executor, quiet=quiet, desc="table1 dgc/glob/greedy"))
    rows, lower = [], {}
    for d in densities:
        for a in ("cc", "dgc", "glob", "greedy"):
            rs = [records[j.key] for j in cc_jobs + other if j.density == d and j.algorithm == a]
            row = {"density": d, "algorithm": a, **summarise(rs), "runs": [j.key for j in cc_jobs + other
                                                                           if j.density == d and j.algorithm == a],
                   "n_given": n_by_density[d] if a in ("dgc", "glob") else None}  # None: chosen by the run
            paper = PAPER_TABLE1.get(d, {}).get(a)
            if paper:
                row["paper"] = dict(zip(("npde_mean", "npde_std", "sensors_mean", "sensors_std"), paper))
            rows.append(row)
        any_rec = next(records[j.key] for j in cc_jobs if j.density == d)
        lower[str(d)] = any_rec["lower_bound_sensors"]
    table = {"rows": rows, "lower_bound_sensors": lower, "repeats": repeats,
             "single_camera_limit_m2": {str(d): next(records[j.key] for j in cc_jobs if j.density == d)
                                        ["single_camera_limit"]["area_m2"] for d in densities},
             "region_area_m2": records[cc_jobs[0].key]["region_area_m2"],
             "n_given": {str(d): n for d, n in n_by_density.items()}}

    def runs_of(d, a):
        return [records[j.key] for j in cc_jobs + other if j.density == d and j.algorithm == a]

    table["cc_vs_glob"] = {str(d): cc_vs_glob(runs_of(d, "cc"), runs_of(d, "glob")) for d in densities}
    panels = {f"d = {d / 1e6:g} Mpx/m², Glob n = {n_by_density[d]}": {a: runs_of(d, a) for a in ("cc", "glob")}
              for d in densities}
    ends = convergence_panels_png(out / "convergence.png", panels)
    table["convergence"] = {str(d): ends[title] for d, title in zip(densities, panels)}
    write_json(out / "table1.json", table)
    (out / "table1.md").write_text(table1_markdown(table))
    panels = []
    for d in densities:
        rec = median_record([records[j.key] for j in cc_jobs if j.density == d])
        problem = problem_for(scenario, rec, overrides)
        panels.append((problem, sensors_of(problem, rec),
                       f"CC median, d = {d / 1e6:g} Mpx/m²: {len(rec['sensors'])} sensors, NPDE "
                       f"{rec['npde_out_of_sample']:.4f} out of sample ({rec['npde']:.4f} in)"))
    layouts_png(out / "fig4.png", panels)
    return table


def cc_vs_glob(cc: list[dict], glob: list[dict]) -> dict:
    """CC's and Glob's runs at one density compared as measured, seed by seed (a seed's runs share their samples):
    in how many seeds each has the lower out-of-sample NPDE (ties: equal), and the means."""
    by_seed = {r["job"]["seed"]: r["npde_out_of_sample"] for r in glob}
    pairs = [(r["npde_out_of_sample"], by_seed[r["job"]["seed"]]) for r in cc if r["job"]["seed"] in by_seed]
    return {"seeds": len(pairs), "cc_lower": sum(a < b for a, b in pairs), "glob_lower": sum(b < a for a, b in pairs),
            "equal": sum(a == b for a, b in pairs),
            "cc_npde_out_of_sample_mean": float(np.mean([r["npde_out_of_sample"] for r in cc])) if cc else None,
            "glob_npde_out_of_sample_mean": float(np.mean(list(by_seed.values()))) if glob else None,
            "cc_sensors_mean": float(np.mean([len(r["sensors"]) for r in cc])) if cc else None,
            "glob_sensors": sorted({len(r["sensors"]) for r in glob})}


def measured_comparison(d: float, c: dict, n_given) -> str:
    """One line of what Table I measured at density d, CC against Glob (`cc_vs_glob`), whichever is lower."""
    if not c.get("seeds"):
        return f"- d = {d / 1e6:g} Mpx/m²: no seed has both a CC and a Glob run."
    cc, gl = c["cc_npde_out_of_sample_mean"], c["glob_npde_out_of_sample_mean"]
    lower = "CC" if cc < gl else "Glob" if gl < cc else "neither (equal means)"
    return (f"- d = {d / 1e6:g} Mpx/m²: Glob given n = {n_given}, CC used {c['cc_sensors_mean']:.2f} sensors on "
            f"average; mean NPDE out of sample CC {cc:.4f}, Glob {gl:.4f}: lower mean {lower}. Seed by seed "
            f"(same samples): CC lower in {c['cc_lower']}, Glob lower in {c['glob_lower']}, equal in "
            f"{c['equal']} of {c['seeds']}.")


def table1_markdown(table: dict) -> str:
    samples = table["rows"][0]["samples_out_of_sample"] if table["rows"] else 0
    given = table.get("n_given", {})
    lines = [f"# Table I: average NPDE and number of sensors ({table['repeats']} runs each)", "",
             f"Region area {table['region_area_m2']:.2f} m². NPDE out of sample: each layout scored on {samples} "
             "fresh samples (the figure compared with the paper's); in sample: on the optimiser's own.", "",
             "CC and greedy choose their number of sensors; DGC and Glob are given n = ⌈mean number of sensors CC "
             "used⌉ at each density (the paper's rule: \"rounding up the number of sensors found by CC\")"
             + (": " + ", ".join(f"{n} at {float(d) / 1e6:g} Mpx/m²" for d, n in given.items()) if given else "")
             + ". The numbers are as measured, whichever algorithm they favour.", "",
             "| d (Mpx/m²) | lower bound | algorithm | n | NPDE out of sample mean (std) | paper | NPDE in sample |"
             " sensors mean (std) | paper | H of [10] (mean) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table["rows"]:
        p = r.get("paper")
        n = r.get("n_given")
        lines.append(
            f"| {r['density'] / 1e6:g} | {table['lower_bound_sensors'][str(r['density'])]} | {r['algorithm']} | "
            f"{'free' if n is None else f'given {n}'} | "
            f"{r['npde_out_of_sample_mean']:.4f} ({r['npde_out_of_sample_std']:.4f}) | "
            f"{f'{p['npde_mean']:.4f} ({p['npde_std']:.4f})' if p else '—'} | "
            f"{r['npde_mean']:.4f} ({r['npde_std']:.4f}) | "
            f"{r['sensors_mean']:.2f} ({r['sensors_std']:.2f}) | "
            f"{f'{p['sensors_mean']:.2f} ({p['sensors_std']:.2f})' if p else '—'} | {r['area_per_pixel_mean']:.3g} |")
    if table.get("cc_vs_glob"):
        lines += ["", "Measured, CC against Glob:"]
        lines += [measured_comparison(float(d), c, given.get(d, "?")) for d, c in table["cc_vs_glob"].items()]
    if table.get("convergence"):
        lines += ["", "convergence.png: CC's and Glob's best NPDE against evaluations, counted in single-sensor "
                  "densities for both (a Glob network of n sensors costs n)."]
    return "\n".join(lines) + "\n"


# --- 3D tables (Sec. VI-B): pre-loaded (known) environment --------------------------------------------------

# Tables II and III of the paper: scenario name -> algorithm -> (mean, std) NPDE; "unknown" is CC on the
# initially unknown environment (5 runs in the paper), the others the pre-loaded column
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


PAPER_3D = {"building": {"cc": (0.206, 0.0246), "glob": (0.564, 0.0835), "unknown": (0.175, 0.0423)},
            "museum": {"cc": (0.0077, 0.0022), "glob": (0.169, 0.0897), "unknown": (0.0102, 0.0046)}}


@dataclass(frozen=True)
class Job3D:
    scenario: str
    algorithm: str  # cc | glob (pre-loaded = known map) | unknown (CC in the closed loop, twin/mission/)
    seed: int
    overrides: str = ""

    @property
    def key(self) -> str:
        return f"{self.algorithm}_s{self.seed}"


def run_job3d(job: Job3D) -> dict:
    from .pipeline3d import build_problem3d, result_record3d, run_placement3d
    scenario = load_scenario(job.scenario, override_text=job.overrides or None)
    problem = build_problem3d(scenario, seed=job.seed)
    if job.algorithm == "unknown":
        from .mission import Mission
        rec = Mission(problem, seed=job.seed).run()
        rec["types_used"] = sorted({s["type"] for s in rec["sensors"]})
        rec["job"] = {"algorithm": job.algorithm, "seed": job.seed, "overrides": job.overrides}
        return rec
    result = run_placement3d(problem, algorithm=job.algorithm, seed=job.seed)
    rec = result_record3d(problem, result)
    rec["types_used"] = sorted({s["type"] for s in rec["sensors"]})
    rec["job"] = {"algorithm": job.algorithm, "seed": job.seed, "overrides": job.overrides}
    return rec


def experiment_table3d(scenario: str, *, repeats: int, out: Path, seed: int = 0, glob_repeats: int | None = None,
                       unknown_repeats: int = 0, executor: Executor | None = None, quiet: bool = False,
                       overrides: str = "", bound_candidates: int = 1000) -> dict:
    """Tables II / III: CC and Glob (n = the whole fleet) on the known geometry (pre-loaded column) and, with
    `unknown_repeats`, CC in the closed loop from an unknown environment, with a Wilcoxon rank-sum test of the
    two CC columns (scipy), as the paper reports. The physical limit is reported twice: the no-overlap limit of
    the best single-robot footprints (`fleet_limit`) and the bound over `bound_candidates` real footprints per
    robot type (`fleet_bound`, with the CC runs' poses among the candidates). `<name>_convergence.png` shows the
    known-map CC and Glob runs' NPDE against evaluations (single-sensor densities for both, `figures.convergence_png`);
    Glob's robots are held to CC's feasibility (collision-free and apart), and runs in which it found no feasible
    layout are counted in the table."""
    executor = executor or LocalExecutor()
    name = load_scenario(scenario).name
    jobs = [Job3D(scenario, "cc", seed + r, overrides) for r in range(repeats)]
    jobs += [Job3D(scenario, "glob", seed + r, overrides)
             for r in range(repeats if glob_repeats is None else max(0, glob_repeats))]
    jobs += [Job3D(scenario, "unknown", seed + r, overrides) for r in range(unknown_repeats)]
    from .pipeline3d import build_problem3d, fleet_bound, fleet_limit, layout_from_record, out_of_sample_npde3d
    built = []

    def twin_problem():  # one twin (the scenario's geometry) for the limits and any re-scoring, built once
        if not built:
            built.append(build_problem3d(load_scenario(scenario, override_text=overrides or None), seed=seed))
        return built[0]

    def rescore(job: Job3D, rec: dict) -> dict:  # a record written before the out-of-sample figure existed
        problem = twin_problem()
        return out_of_sample_npde3d(problem, layout_from_record(problem, rec), seed=job.seed).to_json()

    records = run_jobs(jobs, out, executor=executor, quiet=quiet, desc=name, fn=run_job3d, rescore=rescore)
    rows = []
    for algo in ("cc", "glob", "unknown"):
        rs = [records[j.key] for j in jobs if j.algorithm == algo]
        if not rs:
            continue
        row = {"algorithm": algo, **npde_stats(rs),
               "robots_mean": float(np.mean([len(r["sensors"]) for r in rs])),
               "aerial_only": int(sum(r["types_used"] == ["aerial"] for r in rs)), "repeats": len(rs),
               "wall_time_s_mean": float(np.mean([r["wall_time_s"] for r in rs])),
               "runs": [j.key for j in jobs if j.algorithm == algo]}
        if algo == "unknown":
            row["collisions"] = int(sum(sum(r["collisions"].values()) for r in rs))
            row["sim_time_s_mean"] = float(np.mean([r["sim_time_s"] for r in rs]))
            row["npde_map_mean"] = float(np.mean([r["npde_map"] for r in rs]))
        paper = PAPER_3D.get(name, {}).get(algo)
        if paper:
            row["paper"] = {"npde_mean": paper[0], "npde_std": paper[1]}
        rows.append(row)
    by_algo = {r["algorithm"]: r for r in rows}
    wilcoxon = None
    if "cc" in by_algo and "unknown" in by_algo:
        from scipy.stats import ranksums
        a = [records[k]["npde_out_of_sample"] for k in by_algo["unknown"]["runs"]]
        b = [records[k]["npde_out_of_sample"] for k in by_algo["cc"]["runs"]]
        test = ranksums(a, b)
        wilcoxon = {"statistic": float(test.statistic), "p_value": float(test.pvalue),
                    "significant_at_0.05": bool(test.pvalue < 0.05)}
    problem = twin_problem()
    limit = fleet_limit(problem, seed=seed)
    cc_layouts = [layout_from_record(problem, records[k]) for k in by_algo["cc"]["runs"]] if "cc" in by_algo else []
    bound = fleet_bound(problem, candidates=bound_candidates, seed=seed, layouts=cc_layouts)
    limit["no_overlap_bound"] = bound
    table = {"scenario": name, "map": "known (pre-loaded); unknown: closed loop", "rows": rows,
             "physical_limit": limit, "wilcoxon_unknown_vs_preloaded": wilcoxon}
    known = {a: [records[k] for k in by_algo[a]["runs"]] for a in ("cc", "glob") if a in by_algo}
    if known:
        table["convergence"] = convergence_png(
            out / f"{name}_convergence.png", known,
            title=f"{name}, known map: " + ", ".join(f"{a.upper()} {len(rs)} runs" for a, rs in known.items()))
    if "glob" in known:
        table["glob_without_feasible_layout"] = sum(not r["sensors"] for r in known["glob"])
    write_json(out / f"{name}_table.json", table)
    lines = [f"# {name}: average NPDE; cc and glob: pre-loaded (known) environment, unknown: CC in the closed loop",
             "",
             f"Physical limit (no overlap of the best single-robot footprints): NPDE {limit['limit_npde']:.4f}; "
             "best single-robot coverage " + ", ".join(f"{k} {v:.3f}" for k, v in
                                                       limit["single_robot_coverage"].items()), "",
             f"Bound over real footprints (the larger of no-overlap and max-fusion; {bound['candidates']} candidate poses: the known-map CC "
             f"layouts' and aimed ones; robots apart): NPDE >= {bound['bound_npde']:.4f} (LP relaxation "
             f"{bound['lp_bound_npde']:.4f}); the best layout of those candidates: {bound['layout_npde']:.4f}"
             f"{'' if bound['layout_apart'] else ' (robots not all apart)'}"
             + (f"; CC's in-sample mean (the bound is in sample too) is "
                f"{by_algo['cc']['npde_mean'] / bound['bound_npde']:.2f}x the bound"
                if "cc" in by_algo and bound["bound_npde"] > 0 else "") + ".", "",
             f"NPDE out of sample: each layout scored on {rows[0]['samples_out_of_sample'] if rows else 0} fresh "
             "samples (the figure compared with the paper's and in the Wilcoxon test); in sample: on the "
             "optimiser's own. Unknown: both on the true geometry.", "",
             "| algorithm | runs | NPDE out of sample mean (std) | paper | NPDE in sample | robots used |"
             " aerial only |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        p = r.get("paper")
        lines.append(f"| {r['algorithm']} | {r['repeats']} | "
                     f"{r['npde_out_of_sample_mean']:.4f} ({r['npde_out_of_sample_std']:.4f}) | "
                     f"{f'{p['npde_mean']:.4f} ({p['npde_std']:.4f})' if p else '—'} | "
                     f"{r['npde_mean']:.4f} ({r['npde_std']:.4f}) | {r['robots_mean']:.2f} | "
                     f"{r['aerial_only']} / {r['repeats']} |")
    if "unknown" in by_algo:
        u = by_algo["unknown"]
        lines += ["", f"Unknown: {u['collisions']} collisions in {u['repeats']} runs, {u['sim_time_s_mean']:.0f} s "
                  f"simulated per run, NPDE on the map {u['npde_map_mean']:.4f}."]
    if wilcoxon:
        lines += [f"Wilcoxon rank-sum of the out-of-sample NPDE, unknown vs pre-loaded CC: "
                  f"p = {wilcoxon['p_value']:.3g} "
                  f"({'significant' if wilcoxon['significant_at_0.05'] else 'not significant'} at 0.05)."]
    if "glob" in known:
        lines += ["", f"Glob: the whole fleet, held to CC's feasibility (collision-free, robots apart); "
                  f"{table['glob_without_feasible_layout']} of {len(known['glob'])} runs found no feasible layout."]
    if table.get("convergence"):
        lines += ["", f"{name}_convergence.png: best NPDE against evaluations, counted in single-sensor densities for "
                  "both (a Glob network of n robots costs n). At the end (medians over runs): " + "; ".join(
                      f"{a.upper()} NPDE {c['npde_median']:.4f} in sample, "
                      + (f"{c['npde_out_of_sample_median']:.4f} out of sample, "
                         if c["npde_out_of_sample_median"] is not None else "")
                      + f"{c['evaluations_median']:.0f} evaluations ({c['evaluations_min']:.0f}-"
                      f"{c['evaluations_max']:.0f})" for a, c in table["convergence"].items()) + "."]
    (out / f"{name}_table.md").write_text("\n".join(lines) + "\n")
    return table
