"""The restarts (refinement.best_of_starts): Alg. 1 and the refinement again while the target is missed, the
lowest on the validation samples kept."""
import dataclasses
from types import SimpleNamespace

import pytest

from twin.pipeline import build_problem, run_algorithm
from twin.pipeline import VALIDATION, resampled_evaluator
from twin.placement.result import PlacementResult
from twin.refinement import best_of_starts, start_seed
from twin.scenario import OptimiserSpec, load_scenario


class Tag:
    """A stand-in sensor whose layout scores `v` on the validation samples."""

    def __init__(self, v):
        self.v = v

    def as_sensor(self):
        return self.v


class Validation:
    """Validation samples that score a layout of Tags by its first Tag."""
    region = SimpleNamespace(size=2000)

    def npde(self, sensors):
        return sensors[0]


def fake_result(npde, validation_npde, n=1, evaluations=100, stop_reason="no-improvement"):
    return PlacementResult("cc", npde, [Tag(validation_npde)] * n, evaluations, 10, 1.0, 0,
                           history=[[evaluations, npde]], stop_reason=stop_reason)


def starts_of(results):
    """A `start(seed, o)` that hands out `results` in turn and records (seed, o.max_evaluations)."""
    calls = []

    def start(seed, o):
        calls.append((seed, o.max_evaluations))
        return results[len(calls) - 1]
    return start, calls


O = OptimiserSpec(target_npde=0.01, restarts=2)


def test_the_lowest_on_the_validation_samples_is_kept_with_every_starts_evaluations():
    # in sample the first is lowest; on the validation samples the second is
    results = [fake_result(0.020, 0.040, evaluations=100), fake_result(0.025, 0.030, evaluations=200),
               fake_result(0.030, 0.035, evaluations=300)]
    start, calls = starts_of(results)
    out = best_of_starts(start, O, None, seed=5, validation=Validation())
    assert [s for s, _ in calls] == [5, start_seed(5, 1), start_seed(5, 2)]
    assert len({s for s, _ in calls} | {6, 7}) == 5  # no start shares a seed with the next runs of a sweep
    assert out.npde == 0.025 and out.evaluations == 600 and out.wall_time_s == 3.0 and out.seed == 5
    assert out.events[-1] == (1, "start", 1, 0.025)
    assert out.history[-1] == [600, 0.025] and [e for e, _ in out.history] == sorted(e for e, _ in out.history)


def test_without_validation_samples_the_lowest_in_sample_is_kept():
    start, _ = starts_of([fake_result(0.020, 0.040), fake_result(0.025, 0.030), fake_result(0.030, 0.035)])
    ev = SimpleNamespace(region=SimpleNamespace(size=2000))
    assert best_of_starts(start, O, ev, seed=0).npde == 0.020


def test_covered_layouts_tie_and_fewer_sensors_win():
    # both under the target's threshold on the validation samples: the one with fewer sensors is kept
    start, calls = starts_of([fake_result(0.012, 0.012, n=3), fake_result(0.002, 0.001, n=1),
                              fake_result(0.0, 0.0, n=2)])
    out = best_of_starts(start, O, None, seed=0, validation=Validation())
    assert len(calls) == 2 and len(out.sensors) == 1  # covered: no further start


@pytest.mark.parametrize("first", [fake_result(0.005, 0.005, stop_reason="target"), fake_result(0.001, 0.001)])
def test_a_run_that_meets_the_target_starts_once_and_is_returned_as_it_is(first):
    start, calls = starts_of([first])
    assert best_of_starts(start, O, None, seed=0, validation=Validation()) is first and len(calls) == 1


def test_the_starts_share_max_evaluations_and_none_begins_without_any_left():
    start, calls = starts_of([fake_result(0.5, 0.5, evaluations=400), fake_result(0.4, 0.4, evaluations=500)])
    out = best_of_starts(start, dataclasses.replace(O, max_evaluations=900), None, seed=0, validation=Validation())
    assert [b for _, b in calls] == [900, 500] and out.evaluations == 900 and out.npde == 0.4
    start, calls = starts_of([fake_result(0.5, 0.5)])
    assert best_of_starts(start, dataclasses.replace(O, restarts=0), None, seed=0,
                          validation=Validation()).npde == 0.5 and len(calls) == 1


def test_cc_with_restarts_keeps_a_layout_no_worse_on_the_validation_samples_than_its_first_start():
    """The 2D polygon with three cameras, which cannot cover it to the 1 % target (it needs four): start 0 is the
    run without restarts (the same seed), so the kept layout is at most as high on the validation samples, and
    the run spent more than start 0 alone."""
    scenario = load_scenario("scenarios/polygon2d.yaml", override_text="{sensors: {max_count: 3}, "
                                                                       "optimiser: {patience: 20}}")
    problem = build_problem(scenario, seed=0)
    validation = resampled_evaluator(scenario, seed=0, stream=VALIDATION)
    alone = run_algorithm(dataclasses.replace(problem, scenario=dataclasses.replace(
        scenario, optimiser=dataclasses.replace(scenario.optimiser, restarts=0))), algorithm="cc", seed=4)
    assert alone.stop_reason != "target" and validation.npde([s.as_sensor() for s in alone.sensors]) > 0.01
    out = run_algorithm(problem, algorithm="cc", seed=4)
    kept = [e for e in out.events if e[1] == "start"]
    assert len(kept) == 1 and out.evaluations > alone.evaluations
    assert validation.npde([s.as_sensor() for s in out.sensors]) <= \
        validation.npde([s.as_sensor() for s in alone.sensors]) + 1e-12
    if kept[0][0] == 0:  # start 0 kept: the same layout as without restarts
        assert out.npde == alone.npde
