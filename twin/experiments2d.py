"""The 2D experiments of Sec. VI-A: Fig. 2-3 (n = 5, d = 0.3 Mpx/m²) and Table I (free n, three densities).

Their runs go through the sweep the 3D tables share (`experiments`: jobs, resuming, records, statistics); this
module adds only what the paper's 2D figures and table need: which jobs, their comparison and their reports.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .executor import Executor, LocalExecutor
from .experiments import Job, median_panel, run_jobs, summarise
from .figures import convergence_panels_png, distributions_png, layouts_png
from .pipeline import write_json

# Table I of the paper: density -> algorithm -> (NPDE mean, NPDE std, sensors mean, sensors std)
PAPER_TABLE1 = {
    0.15e6: {"cc": (0.0046, 0.0141, 3.60, 0.49), "dgc": (0.1316, 0.0852, 4, 0), "glob": (0.0037, 0.0086, 4, 0)},
    0.3e6: {"cc": (0.0178, 0.0323, 5.28, 0.66), "dgc": (0.1566, 0.0798, 6, 0), "glob": (0.1432, 0.0106, 6, 0)},
    0.5e6: {"cc": (0.0234, 0.0274, 7.56, 1.02), "dgc": (0.2086, 0.0637, 8, 0), "glob": (0.0499, 0.0270, 8, 0)},
}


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
        panels.append(median_panel(scenario, rs, overrides, lambda rec: (
            f"{a.upper()} median: NPDE {rec['npde_out_of_sample']:.4f} out of sample "
            f"({rec['npde']:.4f} in), H {rec['area_per_pixel']:.3g}")))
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
        panels.append(median_panel(scenario, [records[j.key] for j in cc_jobs if j.density == d], overrides,
                                   lambda rec: (f"CC median, d = {d / 1e6:g} Mpx/m²: {len(rec['sensors'])} sensors, "
                                                f"NPDE {rec['npde_out_of_sample']:.4f} out of sample "
                                                f"({rec['npde']:.4f} in)")))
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
