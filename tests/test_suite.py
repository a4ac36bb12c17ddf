"""The robustness suite (`twin experiment suite`) and the scenes where one robot is enough (issue 15)."""
import json
import shutil
from pathlib import Path

import pytest

from twin.cli import main
from twin.pipeline3d import build_problem3d, out_of_sample_npde3d, run_placement3d
from twin.scenario import load_scenario
from twin.suite import FAIL_FLOOR, FAIL_RATIO, scene_row

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.mark.parametrize("name", ["picture_partition", "single_picture"])
def test_a_picture_one_robot_covers_ends_with_one_robot_below_one_percent_in_20_seeds(name):
    """The constraint-(6) trap (issue 15): before the fix, 18 of 20 seeds of the partition scene ended at NPDE
    0.03-1.0. Every seed must now end with one robot and meet the 3D target (1 %) on fresh samples, each seed
    on its own samples."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    for seed in range(20):
        problem = build_problem3d(scenario, seed=seed)
        result = run_placement3d(problem, algorithm="cc", seed=seed)
        assert len(result.sensors) == 1, (seed, result.npde, len(result.sensors))
        assert result.npde <= 0.01, seed
        assert out_of_sample_npde3d(problem, result.sensors).npde <= 0.01, seed
        assert all(s.sensor_type.feasible(s.params) for s in result.sensors)


def _record(seed, oos, npde=None):
    return {"npde_out_of_sample": oos, "npde": oos if npde is None else npde, "job": {"seed": seed},
            "sensors": [{}], "evaluations": 100, "wall_time_s": 1.0}


def test_a_run_fails_above_the_larger_of_the_floor_and_one_and_a_half_times_the_bound():
    recs = [_record(0, 0.01), _record(1, 0.019), _record(2, 0.021), _record(3, 0.5)]
    row = scene_row("a", recs, {"bound_npde": 0.0, "optimal": True})
    assert row["fail_above"] == FAIL_FLOOR and row["failures"] == 2 and row["failed_seeds"] == [2, 3]
    assert row["ratio_median"] is None  # no ratio to a bound of 0
    row = scene_row("b", recs, {"bound_npde": 0.1, "optimal": True})
    assert row["fail_above"] == pytest.approx(FAIL_RATIO * 0.1) and row["failed_seeds"] == [3]
    assert row["npde_out_of_sample_median"] == pytest.approx(0.02) and row["npde_out_of_sample_worst"] == 0.5
    assert row["ratio_median"] == pytest.approx(0.2)


def test_the_table_says_when_the_bounds_own_layout_breaks_constraint_6():
    from twin.suite import suite_markdown
    recs = [_record(0, 0.05)]
    rows = [scene_row("blind", recs, {"bound_npde": 0.02, "optimal": True, "layout_meets_6": False}),
            scene_row("fits", recs, {"bound_npde": 0.02, "optimal": True, "layout_meets_6": True})]
    assert rows[0]["bound_meets_6"] is False and rows[1]["bound_meets_6"] is True
    table = suite_markdown({"folder": "f", "seeds": 1, "algorithm": "cc", "fail_rule": "r", "failures": 2,
                            "scenes": rows, "skipped_2d": []})
    line = {r: next(x for x in table.splitlines() if x.startswith(f"| {r} |")) for r in ("blind", "fits")}
    assert "breaks (6)" in line["blind"] and "breaks (6)" not in line["fits"]


def test_the_suite_runs_every_3d_scene_of_a_folder_writes_its_tables_and_resumes(tmp_path, capsys):
    folder = tmp_path / "scenes"
    folder.mkdir()
    for name in ("single_picture", "picture_partition", "polygon2d"):
        shutil.copy(SCENARIOS / f"{name}.yaml", folder)
    out = tmp_path / "suite"
    args = ["experiment", "suite", str(folder), "--seeds", "2", "--out", str(out), "--jobs", "2", "--quiet",
            "--bound-candidates", "100"]
    assert main(args) == 0
    suite = json.loads((out / "suite.json").read_text())
    assert [r["scene"] for r in suite["scenes"]] == ["picture_partition", "single_picture"]  # by file name
    assert suite["skipped_2d"] == [str(folder / "polygon2d.yaml")]
    for row in suite["scenes"]:
        assert row["seeds"] == 2 and row["failures"] == 0 and row["robots_median"] == 1
        assert row["npde_out_of_sample_worst"] <= 0.01 and row["bound_npde"] <= row["npde_median"] + 1e-9
    assert "| single_picture |" in (out / "suite.md").read_text()
    runs = sorted((out / "runs").glob("*.json"))
    assert len(runs) == 4
    stamps = [p.stat().st_mtime_ns for p in runs]
    assert main(args) == 0  # resumes: nothing is run again, the same table
    assert [p.stat().st_mtime_ns for p in runs] == stamps
    assert json.loads((out / "suite.json").read_text())["scenes"] == suite["scenes"]


def test_the_suite_refuses_a_folder_without_3d_scenes_in_one_line(tmp_path, capsys):
    shutil.copy(SCENARIOS / "polygon2d.yaml", tmp_path)
    assert main(["experiment", "suite", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no 3D scenario" in err[0]


def test_two_scenes_of_one_name_are_refused_in_one_line(tmp_path, capsys):
    for copy in ("a.yaml", "b.yaml"):
        shutil.copy(SCENARIOS / "single_picture.yaml", tmp_path / copy)
    assert main(["experiment", "suite", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "b.yaml: name:" in err[0] and "needs its own" in err[0]
