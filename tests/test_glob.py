"""Glob as a fair baseline (issue 15, item 5): CC's budget unit, CC's feasibility, and the convergence plot."""
import math

import numpy as np
import pytest

from twin.figures import best_so_far, convergence_png
from twin.placement.cc import CCConfig, CooperativeCMA
from twin.placement.stop import StopCriteria
from twin.placement.cost import NPDEEvaluator
from twin.placement.glob import run_glob
from twin.placement.species import DownwardCamera2D

# the analytic patches and camera of tests/test_cc.py (three 0.6 m squares, each within one footprint)
from test_cc import BOX, CAM, PATCHES, patches_region, sensor_type  # noqa: E402


class NoWestHalf(DownwardCamera2D):
    """A camera that may not stand west of x = 2 m (as if a wall stood there): its `feasible` forbids half the
    box, the half over the patch at (0, 0)."""

    def feasible(self, params) -> bool:
        return bool(params[0] >= 2.0)


class Nowhere(DownwardCamera2D):
    def feasible(self, params) -> bool:
        return False


def keep_xy_apart(type_a, q_a, type_b, q_b) -> bool:
    """CC's keep-apart hook of tests/test_cc.py, without its repair: cameras at least 1.0 m apart in (x, y)."""
    return bool(np.hypot(*(np.asarray(q_a)[:2] - np.asarray(q_b)[:2])) >= 1.0)


def test_glob_counts_n_densities_per_network_it_scores_plus_the_start():
    ev = NPDEEvaluator(patches_region(PATCHES))
    n, popsize, generations = 3, 6, 5
    r = run_glob(ev, [sensor_type()] * n, seed=0, popsize=popsize, stop=StopCriteria(max_iterations=generations))
    assert r.stop_reason == "iterations" and r.iterations == generations
    assert r.evaluations == n * (1 + popsize * generations)  # the start, then popsize networks a generation
    assert ev.density_evaluations == r.evaluations + n  # the densities really computed (+ the final scoring)
    assert [e for e, _ in r.history] == [n * (1 + popsize * g) for g in range(generations + 1)]
    assert all(b <= a for (_, a), (_, b) in zip(r.history, r.history[1:]))  # the best so far


def test_with_a_budget_glob_and_cc_stop_within_one_generation_of_the_same_densities():
    budget, n = 1500, 3
    ev = NPDEEvaluator(patches_region(PATCHES))
    stop = StopCriteria(patience=10**6, max_evaluations=budget)
    glob = run_glob(ev, [sensor_type()] * n, seed=1, stop=stop)
    cfg = CCConfig(n_initial=n, fixed_n=True, stop=stop)
    cc = CooperativeCMA(NPDEEvaluator(patches_region(PATCHES)), [sensor_type()], cfg, seed=1).run()
    glob_generation = n * (4 + int(3 * math.log(4 * n)))  # pycma's default popsize for 4n parameters
    cc_generation = n * cfg.lambda_  # one iteration: lambda candidates per species
    assert glob.stop_reason == cc.stop_reason == "budget"
    assert budget <= glob.evaluations < budget + glob_generation
    assert budget <= cc.evaluations < budget + cc_generation
    assert glob.history[-1][0] == glob.evaluations and cc.history[-1][0] == cc.evaluations  # one unit for both


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_glob_never_returns_cameras_closer_than_the_apart_hook_allows(seed):
    # two patches 0.9 m apart: a camera above each would stand closer than 1.0 m; the start puts both 0.2 m
    # apart, so it is infeasible and Glob must find its way out
    patches = [(1.0, 2.0), (1.9, 2.0)]
    ev = NPDEEvaluator(patches_region(patches, per_patch=200, seed=seed))
    t = sensor_type()
    start = [np.array([1.4, 2.0, 1.5, 0.3]), np.array([1.6, 2.0, 1.5, 0.3])]
    r = run_glob(ev, [t, t], seed=seed, sigma0=(0.25, 18.0), initial_params=start, apart=keep_xy_apart,
                 stop=StopCriteria(patience=30, max_evaluations=4000))
    assert len(r.sensors) == 2 and keep_xy_apart(t, r.sensors[0].params, t, r.sensors[1].params)
    assert r.history[0] == [0, 1.0]  # the infeasible start cost no density and is not a best
    assert r.npde < 0.5
    free = run_glob(ev, [t, t], seed=seed, sigma0=(0.25, 18.0), initial_params=start,
                    stop=StopCriteria(patience=30, max_evaluations=4000))
    assert free.history[0][0] == 2  # without the hook the same start is a network like any other


def test_glob_never_returns_a_camera_where_its_type_is_not_feasible():
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = NoWestHalf(CAM, ((-0.5, -0.5), (4.5, 4.5)), (0.1, 3.0), (0.3, 0.4), BOX)
    start = [np.array([2.5, 1.0, 1.5, 0.0]), np.array([3.0, 3.0, 1.5, 0.0]), np.array([1.0, 1.0, 1.5, 0.0])]
    stop = StopCriteria(patience=20, max_evaluations=3000)
    r = run_glob(ev, [t] * 3, seed=0, initial_params=start, stop=stop)
    assert len(r.sensors) == 3 and all(s.params[0] >= 2.0 for s in r.sensors)
    assert r.history[0][0] == 0  # the start has a camera at x = 1 m: not scored
    free = run_glob(ev, [sensor_type()] * 3, seed=0, initial_params=start, stop=stop)
    assert free.npde < r.npde  # the rule binds: the two patches at x = 0 are out of the allowed cameras' reach


def test_glob_that_finds_no_feasible_layout_says_so():
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = Nowhere(CAM, ((-0.5, -0.5), (4.5, 4.5)), (0.1, 3.0), (0.3, 0.4), BOX)
    r = run_glob(ev, [t] * 2, seed=0, stop=StopCriteria(patience=5))
    assert r.sensors == [] and r.npde == math.inf and r.evaluations == 0 and ev.density_evaluations == 0
    assert r.stop_reason == "no-improvement: no feasible layout found"
    assert all(f == 1.0 for _, f in r.history)


def test_best_so_far_reads_a_history_as_a_step_function():
    h = [[10, 0.5], [20, 0.2], [40, 0.1]]
    got = best_so_far(h, np.array([5.0, 10.0, 39.0, 40.0, 100.0]))
    assert np.isnan(got[0]) and list(got[1:]) == [0.5, 0.2, 0.1, 0.1]


def test_convergence_png_writes_a_non_empty_png_and_returns_the_end_figures(tmp_path):
    runs = {"cc": [{"history": [[5, 0.6], [50, 0.1], [400, 0.004]], "evaluations": 400, "npde_out_of_sample": 0.008},
                   {"history": [[5, 0.7], [80, 0.05], [600, 0.0]], "evaluations": 600, "npde_out_of_sample": 0.002}],
            "glob": [{"history": [[8, 0.9], [120, 0.3], [2000, 0.02]], "evaluations": 2000,
                      "npde_out_of_sample": 0.03}]}
    path = tmp_path / "conv" / "convergence.png"
    ends = convergence_png(path, runs, title="test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert ends["cc"]["evaluations_median"] == 500 and ends["cc"]["npde_median"] == pytest.approx(0.002)
    assert ends["cc"]["npde_out_of_sample_median"] == pytest.approx(0.005)
    assert ends["glob"] == {"npde_median": 0.02, "npde_out_of_sample_median": 0.03, "evaluations_median": 2000,
                            "evaluations_min": 2000, "evaluations_max": 2000, "runs": 1}


def test_glob_stops_at_the_target_by_ccs_rule_margin_and_validation_samples():
    from twin.placement.stop import covered_threshold
    one = PATCHES[:1]  # one patch, which one camera covers
    ev = NPDEEvaluator(patches_region(one))
    target = 0.05
    tol = covered_threshold(target, ev.region.size)
    assert tol == pytest.approx(target - 2 * math.sqrt(target / 150))  # 150 samples: 0.05 - 0.036
    stop = StopCriteria(patience=60, target_npde=target)
    agree = NPDEEvaluator(patches_region(one, seed=1))  # another draw of the same patch
    r = run_glob(ev, [sensor_type()], seed=0, stop=stop, validation=agree)
    assert r.stop_reason == "target" and r.npde <= tol and agree.npde([s.as_sensor() for s in r.sensors]) <= tol
    # validation samples that no layout covers (a patch out of every camera's reach): never "target", and the
    # validation densities are counted
    disagree = NPDEEvaluator(patches_region([(12.0, 12.0)]))
    before = ev.density_evaluations
    r = run_glob(ev, [sensor_type()], seed=0, stop=stop, validation=disagree)
    assert r.stop_reason == "no-improvement" and r.npde <= tol
    spent = ev.density_evaluations - before - 1  # the final scoring (1 density) is not a candidate's
    assert disagree.density_evaluations > 0 and r.evaluations == spent + disagree.density_evaluations
