"""The experiments end to end at reduced budget, and their resume-after-interruption behaviour."""
import json
from pathlib import Path

from twin.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios/polygon2d.yaml")


def test_table1_end_to_end_at_reduced_budget(tmp_path, capsys):
    out = tmp_path / "t1"
    args = ["experiment", "table1", SCENARIO, "--repeats", "2", "--densities", "0.3", "--out", str(out),
            "--budget", "6000", "--jobs", "2", "--quiet", "--scenario-text", "{region: {samples: 1000}}"]
    assert main(args) == 0
    table = json.loads((out / "table1.json").read_text())
    rows = {r["algorithm"]: r for r in table["rows"]}
    assert set(rows) == {"cc", "glob", "dgc", "greedy"}
    for r in rows.values():
        assert {"density", "npde_mean", "npde_std", "npde_out_of_sample_mean", "npde_out_of_sample_std",
                "sensors_mean", "sensors_std", "area_per_pixel_mean", "runs"} <= set(r)
        assert len(r["runs"]) == 2 and r["density"] == 0.3e6 and r["samples_out_of_sample"] == 5000
    assert table["lower_bound_sensors"] == {"300000.0": 4}
    assert rows["cc"]["npde_mean"] < 0.05
    n = rows["glob"]["sensors_mean"]
    assert n == rows["dgc"]["sensors_mean"] and n >= rows["cc"]["sensors_mean"]  # n = ceil(mean CC sensors)
    md = (out / "table1.md").read_text()
    assert "| 0.3 | 4 | cc |" in md and "NPDE out of sample mean (std) | paper | NPDE in sample |" in md
    assert (out / "fig4.png").stat().st_size > 1000
    # Glob's n is stated (the paper's rule, CC's mean rounded up) and the comparison is what was measured
    assert table["n_given"] == {"300000.0": n} and f"| 0.3 | 4 | glob | given {n:g} |" in md
    c = table["cc_vs_glob"]["300000.0"]
    assert c["seeds"] == 2 and c["cc_lower"] + c["glob_lower"] + c["equal"] == 2
    assert "Measured, CC against Glob:" in md and f"Glob given n = {n:g}" in md
    assert (out / "convergence.png").stat().st_size > 1000
    ends = table["convergence"]["300000.0"]
    assert set(ends) == {"cc", "glob"} and ends["glob"]["evaluations_max"] <= 6000 + 120 * n  # one unit, one budget

    # resume: finished runs are not run again; a lost one is
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    lost = out / "runs" / "cc_d0.3_free_s1.json"
    lost.unlink()
    assert main(args) == 0
    assert lost.exists()
    assert all(p.stat().st_mtime_ns == stamps[p.name] for p in (out / "runs").glob("*.json") if p != lost)

    # a record from before the out-of-sample figure is re-scored as the run would have been, and marked so
    old = next((out / "runs").glob("glob_d0.3_*_s0.json"))
    rec = json.loads(old.read_text())
    stripped = {k: v for k, v in rec.items() if k not in ("npde_out_of_sample", "samples_out_of_sample")}
    old.write_text(json.dumps(stripped))
    assert main(args) == 0
    again = json.loads(old.read_text())
    assert again["out_of_sample_rescored"] is True
    assert again["npde_out_of_sample"] == rec["npde_out_of_sample"] and again["samples_out_of_sample"] == 5000


def test_fig3_writes_distributions_and_median_layouts(tmp_path):
    out = tmp_path / "f3"
    assert main(["experiment", "fig3", SCENARIO, "--repeats", "1", "--out", str(out), "--budget", "2000",
                 "--quiet", "--scenario-text", "{region: {samples: 600}}"]) == 0
    s = json.loads((out / "fig3.json").read_text())
    assert [r["algorithm"] for r in s["rows"]] == ["cc", "glob", "dgc"]
    assert all(r["sensors_mean"] == 5 for r in s["rows"])
    assert (out / "fig3.png").stat().st_size > 1000 and (out / "fig2.png").stat().st_size > 1000


def test_table1_markdown_says_glob_is_lower_where_it_measured_so():
    from twin.experiments2d import cc_vs_glob, table1_markdown

    def run(seed, npde, sensors):
        return {"job": {"seed": seed}, "npde_out_of_sample": npde, "sensors": [{}] * sensors}

    cc = [run(0, 0.02, 5), run(1, 0.01, 6)]
    glob = [run(0, 0.005, 6), run(1, 0.01, 6)]
    c = cc_vs_glob(cc, glob)
    assert (c["seeds"], c["cc_lower"], c["glob_lower"], c["equal"]) == (2, 0, 1, 1)
    row = {"density": 0.3e6, "npde_out_of_sample_mean": 0.0, "npde_out_of_sample_std": 0.0, "npde_mean": 0.0,
           "npde_std": 0.0, "sensors_mean": 6.0, "sensors_std": 0.0, "area_per_pixel_mean": 1.0,
           "samples_out_of_sample": 100}
    table = {"repeats": 2, "region_area_m2": 8.0, "lower_bound_sensors": {"300000.0": 4}, "n_given": {"300000.0": 6},
             "rows": [dict(row, algorithm="cc", n_given=None), dict(row, algorithm="glob", n_given=6)],
             "cc_vs_glob": {"300000.0": c}}
    md = table1_markdown(table)
    assert "| 0.3 | 4 | cc | free |" in md and "| 0.3 | 4 | glob | given 6 |" in md
    assert "6 at 0.3 Mpx/m²" in md
    assert "CC 0.0150, Glob 0.0075: lower mean Glob" in md
    assert "CC lower in 0, Glob lower in 1, equal in 1 of 2" in md
