"""Issue 15: what a user gets (the NPDE on fresh samples) and when a run falls short (target, T_c of eq. 6)."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from twin.mission import useful_poses
from twin.commands import summary_npde
from twin.pipeline import OUT_OF_SAMPLE, build_problem, out_of_sample_npde, polygon_samples, shortfall_warnings
from twin.placement.result import PlacedSensor, score_layout
from twin.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
# a 4 m square asking 1 px/m²: every sample a camera sees meets it, so a camera at height z covers its whole
# 40 x 70 deg footprint, (2 z tan 20°)(2 z tan 35°) m², and nothing else (the NPDE is 1 - covered share)
SQUARE = "{region: {vertices: [[0, 0], [4, 0], [4, 4], [0, 4]], samples: 40, density: 1.0}}"
AREA, Z = 16.0, 1.5
FOOTPRINT = (2 * Z * math.tan(math.radians(20))) * (2 * Z * math.tan(math.radians(35)))


@pytest.fixture(scope="module")
def square():
    scenario = load_scenario(ROOT / "scenarios/polygon2d.yaml", override_text=SQUARE)
    return scenario, build_problem(scenario, seed=3)


def camera(problem, x, y, z=Z, theta=0.0):
    return PlacedSensor(problem.sensor_type, np.array([x, y, z, theta]))


def test_a_layout_that_sees_everything_or_nothing_scores_the_same_out_of_sample(square):
    scenario, problem = square
    everything = [camera(problem, 2.0, 2.0, z=10.0)]  # a 7 x 14 m footprint over the 4 m square
    assert score_layout(problem.evaluator, everything) == 0.0
    assert out_of_sample_npde(scenario, everything, seed=3).npde == 0.0
    assert score_layout(problem.evaluator, []) == 1.0
    assert out_of_sample_npde(scenario, [], seed=3).npde == 1.0


def test_a_layout_fitted_to_its_samples_does_worse_on_fresh_ones_as_the_area_says(square):
    """One camera put where it covers the most of the 40 samples: in sample it looks better than its footprint
    allows; on 50x fresh samples it scores 1 - footprint / area, as it should."""
    scenario, problem = square
    grid = np.linspace(1.1, 2.9, 19)  # footprint inside the square wherever it stands
    fitted = min(([camera(problem, x, y)] for x in grid for y in grid),
                 key=lambda layout: score_layout(problem.evaluator, layout))
    in_sample = score_layout(problem.evaluator, fitted)
    truth = 1.0 - FOOTPRINT / AREA  # 0.857
    fresh = out_of_sample_npde(scenario, fitted, seed=3, factor=50)
    assert fresh.samples == 2000
    assert in_sample < truth - 0.05  # fitted: optimistic
    assert fresh.npde == pytest.approx(truth, abs=0.025)  # 3 std of 2000 samples
    assert fresh.npde - in_sample > 0.04


def test_the_fresh_samples_are_seeded_distinct_and_factor_times_as_many(square):
    scenario, problem = square
    layout = [camera(problem, 1.5, 2.0)]
    a = out_of_sample_npde(scenario, layout, seed=3)
    assert a == out_of_sample_npde(scenario, layout, seed=3) and a.samples == 5 * 40
    assert out_of_sample_npde(scenario, layout, seed=4).npde != a.npde
    fresh = polygon_samples(scenario, seed=3, stream=OUT_OF_SAMPLE, factor=5)
    assert fresh.size == 5 * problem.region.size
    seen = {tuple(p) for p in problem.region.points_W}
    assert not seen & {tuple(p) for p in fresh.points_W}
    assert math.isnan(layout[0].contribution)  # scoring out of sample leaves the layout's contributions alone


def test_a_run_that_falls_short_says_so_one_line_each(square):
    scenario, problem = square
    rec = {"npde": 0.9322, "npde_out_of_sample": 0.93, "samples_out_of_sample": 200,
           "sensors": [{"robot": "aerial_0", "contribution": 0.9}, {"robot": "aerial_1", "contribution": 0.003}]}
    o = dataclasses.replace(scenario.optimiser, target_npde=None)  # factor 0.25: T_c = 0.125 for two robots
    assert summary_npde(rec) == "NPDE 0.9322 (out of sample 0.9300, 200 fresh samples)"
    assert shortfall_warnings(rec, o) == ["twin: warning: aerial_1 contributes 0.003 < T_c = 0.125 (eq. 6)"]
    o = dataclasses.replace(o, target_npde=0.01)
    assert shortfall_warnings(rec, o) == [
        "twin: warning: NPDE 0.9322 misses the target 0.01 (out of sample 0.9300)",
        "twin: warning: aerial_1 contributes 0.003 < T_c = 0.125 (eq. 6)"]
    rec.update(npde=0.005, sensors=rec["sensors"][:1])
    assert shortfall_warnings(rec, o) == []  # the in-sample NPDE is what meets the target


def test_the_loop_drives_only_to_poses_contributing_at_least_t_c(square):
    """useful_poses, which picks the closed loop's goals (Mission.pick_goals): a camera inside another's
    footprint contributes nothing, one that adds a sliver less than T_c = 0.25 / 3; neither is a goal."""
    scenario, problem = square
    big = camera(problem, 2.0, 2.0, z=2.5)
    inside = camera(problem, 2.0, 2.0, z=1.0)
    sliver = camera(problem, 0.8, 2.0, z=1.0)  # mostly under the big one
    useful, idle = useful_poses(problem.evaluator, [big, inside, sliver], 0.25)
    assert useful == [big] and idle == [inside, sliver]
    assert inside.contribution == 0.0 and 0.0 < sliver.contribution < 0.25 / 3 <= big.contribution
    corner = camera(problem, 3.2, 3.2, z=2.0)  # a quarter of the covered samples are its own
    useful, idle = useful_poses(problem.evaluator, [big, corner], 0.25)
    assert useful == [big, corner] and not idle and corner.contribution > 0.25 / 2
