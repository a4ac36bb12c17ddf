"""The 3D tables of Sec. VI-B (Tables II and III): CC and Glob on the pre-loaded (known) environment and CC in
the closed loop from an unknown one, against the paper's numbers and the fleet's physical limit.

A `Job3D` runs on the sweep the 2D experiments share (`experiments.run_jobs`: one file per run, resumable);
that sweep is all the two have in common, so each table reads alone.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .executor import Executor, LocalExecutor
from .experiments import npde_stats, run_jobs
from .figures import convergence_png
from .pipeline import write_json
from .scenario import load_scenario

# Tables II and III of the paper: scenario name -> algorithm -> (mean, std) NPDE; "unknown" is CC on the
# initially unknown environment (5 runs in the paper), the others the pre-loaded column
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
    from .outputs3d import result_record3d
    from .pipeline3d import build_problem3d, run_placement3d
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
    from .bounds3d import fleet_bound, fleet_limit
    from .outputs3d import layout_from_record
    from .pipeline3d import build_problem3d, out_of_sample_npde3d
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
