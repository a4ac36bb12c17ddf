"""Alg. 1 on problems whose answer is known."""
import dataclasses
import json
import math

import numpy as np
import pytest

from twin.placement.camera import Camera
from twin.placement.cc import CCConfig, CooperativeCMA
from twin.placement.stop import StopCriteria
from twin.placement.cost import NPDEEvaluator, Region
from twin.placement.result import PlacedSensor, score_layout
from twin.placement.species import DownwardCamera2D
from twin.scenario import OptimiserSpec

CAM = Camera(0.010, (10e-6, 10e-6), (40.0, 70.0))
DENSITY = 0.3e6
BOX = [(-0.5, -0.5), (4.5, -0.5), (4.5, 4.5), (-0.5, 4.5)]
# 0.6 m squares: each fits inside one camera's full-density footprint (about 1.0 x 2.0 m at z = 1.5 m) and they
# are farther apart (4 m) than a footprint is long.
PATCHES = [(0.0, 0.0), (4.0, 0.0), (0.0, 4.0)]
UNREACHABLE = (12.0, 12.0)  # 7.5 m outside the box the cameras may hover over: no pose sees it


def patches_region(centres, per_patch=150, seed=0):
    rng = np.random.default_rng(seed)
    pts = np.vstack([np.column_stack([rng.uniform(cx - 0.3, cx + 0.3, per_patch),
                                      rng.uniform(cy - 0.3, cy + 0.3, per_patch), np.zeros(per_patch)])
                     for cx, cy in centres])
    m = len(pts)
    return Region(pts, np.tile([0.0, 0.0, 1.0], (m, 1)), np.full(m, DENSITY), area=0.36 * len(centres))


STEP = (0.25, 18.0)  # the polish's first step in these tests, (m, degrees): 5 % of the 5 m box, 18 deg


def sensor_type(max_count=64):
    return DownwardCamera2D(CAM, ((-0.5, -0.5), (4.5, 4.5)), (0.1, 3.0), (0.3, 0.4), BOX, max_count=max_count)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_three_patches_end_with_exactly_three_contributing_sensors(seed):
    ev = NPDEEvaluator(patches_region(PATCHES, seed=seed))
    result = CooperativeCMA(ev, [sensor_type()], CCConfig(), seed=seed).run()
    assert result.npde < 0.005
    assert len(result.sensors) == 3
    assert all(s.contribution > 0.2 for s in result.sensors)
    seen = sorted(min(range(3), key=lambda k: np.hypot(*(s.params[:2] - PATCHES[k]))) for s in result.sensors)
    assert seen == [0, 1, 2]  # one sensor over each patch
    events = result.to_json()["events"]
    assert [e[1] for e in events].count("add") >= 2  # it grew from one species, as Alg. 1 lines 20-21 do


@pytest.mark.parametrize("seed", [0, 1])
def test_an_unreachable_fourth_patch_stays_uncovered_and_wastes_no_sensor(seed):
    ev = NPDEEvaluator(patches_region(PATCHES + [UNREACHABLE], seed=seed))
    result = CooperativeCMA(ev, [sensor_type()], CCConfig(), seed=seed).run()
    assert result.npde == pytest.approx(0.25, abs=0.005)  # exactly the fourth patch's share, no more
    assert len(result.sensors) == 3


def test_fixed_n_keeps_n_species_and_is_reproducible():
    ev = NPDEEvaluator(patches_region(PATCHES))
    counts = []
    cfg = CCConfig(n_initial=4, fixed_n=True, stop=StopCriteria(patience=20, max_evaluations=3000))
    runs = [CooperativeCMA(ev, [sensor_type()], cfg, seed=5,
                           on_iteration=lambda cc: counts.append(len(cc.population))).run() for _ in range(2)]
    assert set(counts) == {4}
    a, b = (json.dumps({k: v for k, v in r.to_json().items() if k != "wall_time_s"}) for r in runs)
    assert a == b


def test_heterogeneous_species_respect_each_types_fleet_size():
    ev = NPDEEvaluator(patches_region(PATCHES))
    wide = Camera(0.010, (10e-6, 10e-6), (60.0, 80.0))
    types = [sensor_type(max_count=1),
             DownwardCamera2D(wide, ((-0.5, -0.5), (4.5, 4.5)), (0.2, 2.0), (0.3, 0.4), BOX, max_count=1,
                              name="wide")]
    seen = []
    CooperativeCMA(ev, types, CCConfig(stop=StopCriteria(patience=30, max_evaluations=4000)), seed=0,
                   on_iteration=lambda cc: seen.append(sorted(s.type.name for s in cc.population))).run()
    assert all(len(names) == len(set(names)) for names in seen)  # never two of a type with max_count 1
    assert max(len(n) for n in seen) <= 2


def test_stops_at_the_evaluation_budget_and_at_the_target():
    ev = NPDEEvaluator(patches_region(PATCHES))
    r = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=StopCriteria(max_evaluations=500)), seed=0).run()
    assert r.stop_reason == "budget" and r.evaluations < 500 + 8 * 5
    r = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=StopCriteria(target_npde=0.5)), seed=0).run()
    assert r.stop_reason == "target" and r.npde <= 0.5
    fixed = CCConfig(n_initial=2, fixed_n=True, stop=StopCriteria(target_npde=0.5, patience=200))
    r = CooperativeCMA(ev, [sensor_type()], fixed, seed=0).run()  # a fixed n has no removal trial to wait for
    assert r.stop_reason == "target" and len(r.sensors) == 2


def test_the_network_a_removal_leaves_is_scored_before_a_species_is_added():
    """The constraint-(6) trap: one sensor covers the patch, a second sees nothing (eq. 11: 0 < T_c), so the
    pair is never an incumbent. Lines 16-17 remove the second and lines 20-21 add a new one in the same step;
    the one-sensor network between them must be scored, and it is the best layout there is."""
    ev = NPDEEvaluator(patches_region(PATCHES[:1]))
    t = sensor_type()
    cc = CooperativeCMA(ev, [t], CCConfig(stop=StopCriteria(patience=30, max_iterations=80)), seed=3,
                        initial_params=[(t, np.array([0.0, 0.0, 1.5, 0.0])), (t, np.array([4.0, 4.0, 1.5, 0.0]))])
    result = cc.run()
    events = [(i, what, n) for i, what, n, _ in result.to_json()["events"]]
    first_remove = next(i for i, what, _ in events if what == "remove")
    assert (first_remove, "best", 1) in events  # recorded in the removal's own step, before the new species
    assert not any(what == "best" for i, what, _ in events if i < first_remove)  # the pair broke (6) until then
    assert len(result.sensors) == 1 and result.npde < 0.005


@pytest.mark.parametrize("lambda_", [1, 4, 8, 16])
def test_a_species_rests_after_as_many_failures_as_a_searching_one_makes_once_in_a_hundred(lambda_):
    from twin.placement.cc import rest_generations
    from twin.placement.cmaes import success_target
    p = success_target(lambda_)
    r = rest_generations(lambda_, p)
    assert (1 - p) ** (lambda_ * r) <= 0.01 < (1 - p) ** (lambda_ * (r - 1))


def test_a_resting_species_wakes_only_for_a_change_it_can_feel():
    """Eq. (9) differs between a species' candidates only on the samples it sees, and eq. (7) is 0 wherever one
    sensor alone meets the required density: a change elsewhere, or above the requirement, leaves it resting."""
    ev = NPDEEvaluator(patches_region(PATCHES[:2]))
    t = sensor_type()
    over = lambda k: (t, np.array([*PATCHES[k], 1.5, 0.0]))  # noqa: E731
    cc = CooperativeCMA(ev, [t], CCConfig(fixed_n=True), seed=0, initial_params=[over(0), over(0), over(1)])
    cc.begin()
    a, b, c = cc.population
    for sp in cc.population:
        sp.resting = True
    patch0 = np.arange(ev.region.size) < 150
    assert (cc.cache.densities[a.key][patch0] > 0).all() and not (cc.cache.densities[c.key][patch0] > 0).any()
    cc._set_density(a, np.where(patch0, 2.0 * DENSITY, 0.0))  # above the requirement before and after
    cc._set_density(a, np.where(patch0, 3.0 * DENSITY, 0.0))
    assert a.resting and b.resting and c.resting
    cc._set_density(a, np.where(patch0, 0.5 * DENSITY, 0.0))  # below it on patch 0: b can now do better
    assert not b.resting and c.resting
    cc._add_species(t, np.array([*PATCHES[1], 1.5, 0.0]))  # a newcomer over patch 1 wakes c
    assert not c.resting


def test_resting_species_cost_nothing_and_the_layout_is_as_good():
    """Three cameras over three 2 m squares 4 m apart, each larger than what one camera covers at the density:
    each converges to its own local optimum, with error left. Resting, each stops costing densities there,
    while without rest (Alg. 1 as printed) every one spends λ per iteration until the patience runs out."""
    rng = np.random.default_rng(0)
    pts = np.vstack([np.column_stack([rng.uniform(cx - 1.0, cx + 1.0, 300), rng.uniform(cy - 1.0, cy + 1.0, 300),
                                      np.zeros(300)]) for cx, cy in PATCHES])
    ev = NPDEEvaluator(Region(pts, np.tile([0.0, 0.0, 1.0], (900, 1)), np.full(900, DENSITY), area=12.0))
    t = sensor_type()
    start = [(t, np.array([cx + 0.3, cy - 0.2, 1.5, 0.3])) for cx, cy in PATCHES]
    runs = {}
    for rest in (True, False):
        spent = []
        cfg = CCConfig(fixed_n=True, rest=rest, stop=StopCriteria(patience=60))
        r = CooperativeCMA(ev, [t], cfg, seed=0, initial_params=start,
                           on_iteration=lambda cc: spent.append(cc.evaluations)).run()
        runs[rest] = (r, np.diff(spent))
    (rested, steps), (printed, every) = runs[True], runs[False]
    assert 0.05 < printed.npde and rested.npde <= printed.npde + 0.01  # error is left; resting loses < 1 %
    assert (every[-10:] == 3 * 8).all()  # Alg. 1: λ = 8 per species and iteration to the end
    assert (steps[-10:] == 0).all()  # all three rest: nothing is spent until the stop
    assert rested.evaluations < 0.5 * printed.evaluations


def test_stagnation_counts_the_species_that_search():
    """Line 15's window I = 5n counts the species that can still improve the network: when every species
    rests, the network stagnates after one iteration without improvement."""
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type()
    cc = CooperativeCMA(ev, [t], CCConfig(), seed=0, initial_params=[(t, np.array([*c, 1.5, 0.0])) for c in PATCHES])
    cc.begin()
    history = [0.5, 0.5]
    cc.iteration = 1
    assert not cc._stagnating(history, last_change=0)  # three search: I = 15 iterations
    for sp in cc.population:
        sp.resting = True
    assert cc._stagnating(history, last_change=0)


def fresh_npde(sensors, centres, seed):
    """Eq. (9) of a layout on 5x as many fresh samples of the same patches (another seed): what a user gets."""
    return score_layout(NPDEEvaluator(patches_region(centres, per_patch=750, seed=1000 + seed)), sensors)


@pytest.mark.parametrize("seed", range(20))
def test_a_patch_one_sensor_covers_ends_with_one_sensor_below_the_target(seed):
    """Issue 15: with a target of 1 %, every seed ends with one sensor and meets the target out of sample. The
    stop waits for the removal trial (a covered pair tries to do with one) and for the Monte-Carlo margin."""
    centres = [(1.0, 2.0)]
    ev = NPDEEvaluator(patches_region(centres, per_patch=2000, seed=seed))
    result = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=StopCriteria(patience=50, target_npde=0.01)),
                            seed=seed).run()
    assert len(result.sensors) == 1
    assert result.npde <= 0.01 - 2 * np.sqrt(0.01 / 2000)  # the stop's margin
    assert fresh_npde(result.sensors, centres, seed) <= 0.01


def test_a_layout_meets_the_target_only_if_the_validation_samples_agree():
    """CC's own samples see one patch; the validation draw sees a second one no pose of the box covers. On its
    own samples the layout is covered (NPDE 0), but the target stop waits for the validation samples, which
    never agree: CC stops by patience. Without validation samples it stops at the target."""
    ev = NPDEEvaluator(patches_region(PATCHES[:1]))
    stop = StopCriteria(patience=20, target_npde=0.01)
    alone = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=stop), seed=0).run()
    assert alone.stop_reason == "target" and alone.npde == 0.0
    checked = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=stop), seed=0,
                             validation=NPDEEvaluator(patches_region([PATCHES[0], UNREACHABLE], seed=7))).run()
    assert checked.stop_reason == "no-improvement" and checked.npde == 0.0
    assert checked.evaluations > alone.evaluations


class KeepXYApart:
    """An `apart` hook with CC's repair: cameras at least 1.0 m apart in (x, y)."""
    GAP = 1.0

    def __call__(self, type_a, q_a, type_b, q_b):
        return np.hypot(*(np.asarray(q_a)[:2] - np.asarray(q_b)[:2])) >= self.GAP

    def push(self, type_a, q_a, type_b, q_b):
        q = np.asarray(q_a, float).copy()
        d = q[:2] - np.asarray(q_b)[:2]
        q[:2] = np.asarray(q_b)[:2] + d / max(np.linalg.norm(d), 1e-9) * (self.GAP + 1e-3)
        return q


@pytest.mark.parametrize("seed", [0, 1])
def test_apart_cameras_covering_two_close_patches_stand_apart_and_still_cover(seed):
    # two patches 0.9 m apart: one camera above each would stand closer than 1.0 m, so both must stand a little
    # outside their patch's centre (a footprint of ~1.0 x 2.0 m leaves room for that)
    patches = [(1.0, 2.0), (1.9, 2.0)]
    ev = NPDEEvaluator(patches_region(patches, per_patch=200, seed=seed))
    hook = KeepXYApart()
    cc = CooperativeCMA(ev, [sensor_type()], CCConfig(), seed=seed, apart=hook)
    result = cc.run()
    assert result.npde < 0.02
    qs = [s.params for s in result.sensors]
    assert all(hook(None, a, None, b) for i, a in enumerate(qs) for b in qs[i + 1:])


def test_a_candidate_too_close_is_pushed_away_not_dropped():
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type()
    cc = CooperativeCMA(ev, [t], CCConfig(), seed=0, apart=KeepXYApart(),
                        initial_params=[(t, np.array([2.0, 2.0, 1.5, 0.3])), (t, np.array([3.0, 3.0, 1.5, 0.3]))])
    cc.begin()
    a, b = cc.population
    q = cc._pushed_apart(t, np.array([2.2, 2.0, 1.5, 0.3]), skip=b)  # 0.2 m from a
    assert q is not None and np.hypot(*(q[:2] - a.representative[:2])) == pytest.approx(1.001)
    assert np.allclose(q[1:], [2.0, 1.5, 0.3])  # straight away from a, the rest unchanged
    plain = CooperativeCMA(ev, [t], CCConfig(), seed=0, apart=lambda *args: KeepXYApart()(*args))
    plain.begin()
    assert plain._pushed_apart(t, np.array([2.2, 2.0, 1.5, 0.3])) is None  # no push: no repair


def _without_wall_time(result):
    return json.dumps({k: v for k, v in result.to_json().items() if k != "wall_time_s"})


# --- the joint polish (placement.polish) -----------------------------------------------------------------------

def test_the_polish_brings_an_offset_layout_back_over_its_patches():
    from twin.placement.polish import polish_layout
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type()
    off = [PlacedSensor(t, np.array([cx + 0.5, cy + 0.4, 1.5, 0.0])) for cx, cy in PATCHES]
    start = score_layout(ev, off)
    p = polish_layout(ev, off, sigma0=STEP, patience=20, seed=0)
    assert start > 0.1 and p.npde < 0.01
    assert p.npde == pytest.approx(score_layout(ev, p.layout))
    nearest = sorted(min(range(3), key=lambda k: np.hypot(*(s.params[:2] - PATCHES[k]))) for s in p.layout)
    assert nearest == [0, 1, 2]  # the same three sensors, each back over its own patch
    f = [h[1] for h in p.history]
    assert f[0] == pytest.approx(start) and all(b <= a for a, b in zip(f, f[1:]))


def test_the_polish_never_returns_robots_closer_than_apart_allows():
    from twin.placement.polish import polish_layout, violations
    # two patches 0.9 m apart, cameras that must stand 2.5 m apart in x: the best layout presses them together
    # as far as allowed, so without the rule the polish would end closer
    apart = lambda ta, qa, tb, qb: abs(qa[0] - qb[0]) >= 2.5
    ev = NPDEEvaluator(patches_region([(1.0, 2.0), (1.9, 2.0)], per_patch=200))
    t = sensor_type()
    yaw = np.pi / 2  # the footprints' long sides along x
    layout = [PlacedSensor(t, np.array([0.0, 2.0, 1.5, yaw])), PlacedSensor(t, np.array([2.9, 2.0, 1.5, yaw]))]
    start = score_layout(ev, layout)
    p = polish_layout(ev, layout, apart=apart, sigma0=STEP, patience=20, seed=1)
    a, b = (s.params for s in p.layout)
    assert start > 0.3 and p.npde < 0.03
    assert 2.5 <= abs(a[0] - b[0]) < 2.55  # pressed against the rule, not past it
    assert violations([t, t], [a, b], apart) == 0 and all(t.feasible(s.params) for s in p.layout)
    free = polish_layout(ev, layout, sigma0=STEP, patience=20, seed=1)
    assert violations([t, t], [s.params for s in free.layout], apart) == 1  # the rule is what held them
    assert free.npde <= p.npde


def test_the_polish_takes_no_layout_that_breaks_constraint_6():
    from twin.placement.polish import polish_layout
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type()
    off = [PlacedSensor(t, np.array([cx + 0.5, cy + 0.4, 1.5, 0.0])) for cx, cy in PATCHES]
    # T_c = 2 / n: no layout has each sensor contribute twice its share, the start included, so there is no
    # result (inf), and the layout handed back is the start
    p = polish_layout(ev, off, sigma0=STEP, patience=10, contribution_factor=2.0, seed=0)
    assert p.npde == np.inf and p.evaluations > 10 * 3
    assert all(np.array_equal(a.params, b.params) for a, b in zip(p.layout, off))


def test_a_polished_result_goes_on_from_where_cc_stopped():
    from twin.placement.polish import polished_result
    ev = NPDEEvaluator(patches_region(PATCHES))
    cfg = CCConfig(n_initial=3, fixed_n=True, stop=StopCriteria(patience=10, max_evaluations=300))
    cc = CooperativeCMA(ev, [sensor_type()], cfg, seed=0)  # three sensors, stopped short of covering the patches
    result = cc.run()
    out = polished_result(ev, result, sigma0=STEP, patience=10, seed=0)
    assert out.npde < result.npde - 0.05 and out.npde == pytest.approx(score_layout(ev, out.sensors))
    assert out.history[:len(result.history)] == result.history
    evals, f = zip(*out.history)
    assert all(b >= a for a, b in zip(evals, evals[1:])) and all(b <= a for a, b in zip(f, f[1:]))
    assert out.history[-1] == [out.evaluations, out.npde]
    assert out.events[-1] == (result.iterations, "polish", len(out.sensors), out.npde)
    assert len(out.sensors) == len(result.sensors)
    again = polished_result(ev, result, sigma0=STEP, patience=10, seed=0)
    assert _without_wall_time(again) == _without_wall_time(out)  # seeded
    empty = dataclasses.replace(result, sensors=[], npde=float("inf"))
    assert polished_result(ev, empty, patience=10) is empty  # no incumbent, nothing to polish


def test_the_refinement_runs_by_default_within_twice_as_many_densities_again_as_alg1_spent():
    from twin.refinement import refined
    ev = NPDEEvaluator(patches_region(PATCHES))
    result = CooperativeCMA(ev, [sensor_type()], CCConfig(stop=StopCriteria(patience=10, max_evaluations=600)),
                            seed=0).run()
    o = OptimiserSpec(gamma=list(STEP), patience=10)  # the defaults otherwise: refine on
    assert refined(ev, result, dataclasses.replace(o, refine=False)) is result  # off: Alg. 1 alone (the paper)
    assert refined(ev, dataclasses.replace(result, stop_reason="target"), o).stop_reason == "target"  # nothing to do
    spent = dataclasses.replace(o, max_evaluations=result.evaluations)
    assert refined(ev, result, spent) is result  # CC used the whole budget
    out = refined(ev, result, o)
    # the polish alone (no fleet, as in 2D): at most twice as many densities again as Alg. 1 spent; checked
    # between generations (11 candidates of 3 sensors)
    assert result.evaluations < out.evaluations <= 3 * result.evaluations + 11 * 3
    assert out.npde <= result.npde and out.events[-1][1] == "polish"
    capped = refined(ev, result, dataclasses.replace(o, max_evaluations=result.evaluations + 300))
    assert result.evaluations + 300 <= capped.evaluations <= result.evaluations + 300 + 11 * 3


# --- re-choosing the fleet's poses after Alg. 1 (swap.swapped_layout, swap.swapped_result) --------------------

def _over(t, patches):
    return [PlacedSensor(t, np.array([cx, cy, 1.5, 0.0])) for cx, cy in patches]


def _result_with(ev, t, layout):
    """A CC result on `ev` whose incumbent is `layout`."""
    npde = score_layout(ev, layout)
    return dataclasses.replace(CooperativeCMA(ev, [t], CCConfig(stop=StopCriteria(patience=5)), seed=0).run(),
                               sensors=layout, npde=npde, lowest=(npde, layout))


@pytest.mark.parametrize("p", [np.inf, 2.0])
def test_the_npde_with_each_candidate_added_is_eq9_of_each_network(p):
    from twin.placement.cost import Combination
    region = patches_region(PATCHES)
    rng = np.random.default_rng(0)
    weighted = dataclasses.replace(region, weights=rng.uniform(0.5, 2.0, region.size))
    for r in (region, weighted):
        ev = NPDEEvaluator(r, combination=Combination(p))
        D = rng.uniform(0.0, 2 * DENSITY, (600, r.size)) * (rng.random((600, r.size)) < 0.3)
        network = list(D[:2])
        got = ev.npde_with_each(ev.combination.partial(np.array(network)), D, chunk=128)
        assert got == pytest.approx([ev.npde_of_densities(network + [d]) for d in D], abs=1e-12)


def test_the_swap_adds_an_unused_robot_where_it_lowers_the_npde_most():
    from twin.placement.swap import swapped_layout
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type(max_count=3)
    two = _over(t, PATCHES[:2])
    before = score_layout(ev, two)
    out, f, spent = swapped_layout(ev, two, [t], rng=np.random.default_rng(0), per_type=300)
    assert len(out) == 3 and spent == 300 + 2 and f == pytest.approx(score_layout(ev, out))
    assert any(np.argmin([np.hypot(*(s.params[:2] - np.array(c))) for c in PATCHES]) == 2
                                   for s in out)  # a robot over the patch nobody saw
    assert f < before - 0.05  # random candidates only (the 2D cameras do not aim)
    # the keep-apart rule holds every robot: 4.5 m apart in (x, y), with robots over patches 1 and 2 (5.7 m
    # apart), leaves no place for one over patch 0 (4 m from each): two patches of three stay the best
    far = lambda ta, qa, tb, qb: np.hypot(*(np.asarray(qa)[:2] - np.asarray(qb)[:2])) >= 4.5
    apart_two = _over(t, PATCHES[1:])
    out, f, _ = swapped_layout(ev, apart_two, [t], apart=far, rng=np.random.default_rng(0), per_type=300)
    assert all(far(None, a.params, None, b.params) for i, a in enumerate(out) for b in out[i + 1:])
    assert f is None and len(out) == 2  # nothing beat the start: it comes back, NPDE None
    # a covered region: nothing lowers eq. (9), the layout comes back as it was
    three = _over(sensor_type(max_count=5), PATCHES)
    assert score_layout(ev, three) == 0.0
    out, f, _ = swapped_layout(ev, three, [three[0].sensor_type], rng=np.random.default_rng(0), per_type=100)
    assert f is None and sorted(s.params.tolist() for s in out) == sorted(s.params.tolist() for s in three)


def test_the_grown_layout_adds_the_candidate_that_lowers_the_npde_most_whatever_constraint_6_says():
    from twin.placement.swap import grown_layout
    ev = NPDEEvaluator(patches_region(PATCHES))
    t = sensor_type(max_count=3)
    two = _over(t, PATCHES[:2])
    grown, spent = grown_layout(ev, two, [t], rng=np.random.default_rng(0), per_type=300)
    assert spent == 300 + 2 and len(grown) == 3 and grown[:2] == two
    newcomer = grown[2].params[:2]
    assert int(np.argmin([np.hypot(*(newcomer - np.array(c))) for c in PATCHES])) == 2  # the patch nobody saw
    assert score_layout(ev, grown) < score_layout(ev, two) - 0.05  # random candidates only (2D cameras do not aim)
    # a covered region: the newcomer removes nothing (under any T_c) and still comes, as the polish's start
    full = _over(sensor_type(max_count=4), PATCHES)
    grown, _ = grown_layout(ev, full, [full[0].sensor_type], rng=np.random.default_rng(0), per_type=50)
    score_layout(ev, grown)
    assert len(grown) == 4 and grown[3].contribution == 0.0
    # no room in the fleet (three robots of three): no start, no densities
    assert grown_layout(ev, _over(t, PATCHES), [t], rng=np.random.default_rng(0)) == (None, 0)


def test_the_swap_moves_a_robot_off_a_patch_another_already_covers_when_the_fleet_has_no_room():
    # a move that only adds could not do it: two robots over patch 0 and a fleet of two; one belongs over patch 1
    from twin.placement.swap import swapped_layout
    ev = NPDEEvaluator(patches_region(PATCHES[:2]))
    t = sensor_type(max_count=2)
    doubled = _over(t, [PATCHES[0], (0.1, 0.1)])
    before = score_layout(ev, doubled)
    assert before > 0.45  # patch 1 unseen: half the samples
    out, f, _ = swapped_layout(ev, doubled, [t], rng=np.random.default_rng(0), per_type=300)
    assert len(out) == 2 and f == pytest.approx(score_layout(ev, out))
    assert f < before - 0.15  # random candidates only (the 2D cameras do not aim): part of patch 1 seen
    nearest = sorted(int(np.argmin([np.hypot(*(s.params[:2] - np.array(c))) for c in PATCHES[:2]])) for s in out)
    assert nearest == [0, 1]
    assert min(s.contribution for s in out) >= 0.25 / 2  # constraint (6), contributions set


def test_the_swap_keeps_constraint_6_and_does_not_depend_on_the_layouts_order():
    from twin.placement.swap import swapped_layout, swapped_result
    patches = PATCHES + [(2.0, 2.0)]
    ev = NPDEEvaluator(patches_region(patches))
    t = sensor_type(max_count=4)
    two = _over(t, patches[:2])
    result = _result_with(ev, t, two)
    out = swapped_result(ev, result, [t], per_type=300, seed=0)
    assert len(out.sensors) == 4 and out.npde < result.npde - 0.1  # random candidates: parts of the patches
    assert out.npde == pytest.approx(score_layout(ev, out.sensors))
    assert min(s.contribution for s in out.sensors) >= 0.25 / 4
    assert out.events[-1] == (result.iterations, "swap", 4, out.npde)
    assert out.history[:len(result.history)] == result.history and out.history[-1] == [out.evaluations, out.npde]
    assert out.evaluations == result.evaluations + 300 + 2
    reversed_ = swapped_result(ev, dataclasses.replace(result, sensors=two[::-1]), [t], per_type=300, seed=0)
    assert _without_wall_time(reversed_) == _without_wall_time(out)  # a result.json lists robots by name
    # T_c above what any second robot can give: the search keeps to one robot's networks
    strict, f, _ = swapped_layout(ev, two[:1], [t], rng=np.random.default_rng(0), per_type=300,
                                  contribution_factor=2.0)
    assert len(strict) == 1


def test_the_refinement_swaps_then_polishes_within_its_budget_and_only_when_the_scenario_asks():
    from twin.refinement import refined
    patches = PATCHES + [(2.0, 2.0)]
    ev = NPDEEvaluator(patches_region(patches))
    t = sensor_type(max_count=4)
    result = _result_with(ev, t, _over(t, patches[:2]))
    o = OptimiserSpec(patience=10, gamma=list(STEP))
    for cap in (600, 2000, 4000):
        before = ev.density_evaluations
        out = refined(ev, dataclasses.replace(result, evaluations=cap), o, fleet=[t])
        real = ev.density_evaluations - before
        assert out.evaluations - cap == real  # every density counted
        # the swap and the polish within twice as much again; the fleet is full after the swap (no grow)
        assert real <= 2 * cap + 4 * 12  # checked once per generation: one more of pycma's 12 of 4
        assert [e[1] for e in out.events[-2:]] == ["swap", "polish"]
        swap_spent = out.history[len(result.history)][0] - cap  # the swap's entry comes first after CC's
        assert swap_spent <= cap // 2  # its candidates get at most half of the step's densities
        assert len(out.sensors) == 4 and out.npde < result.npde - 0.1  # random candidates: parts of the patches
        assert out.npde == pytest.approx(score_layout(ev, out.sensors))
    assert [e[1] for e in refined(ev, dataclasses.replace(result, evaluations=4000), o).events[-1:]] == \
        ["polish"]  # no fleet (2D): no swap
    fixed = refined(ev, dataclasses.replace(result, evaluations=4000), dataclasses.replace(o, fixed_n=True),
                    fleet=[t])  # a fixed n (no constraint 6) keeps its robots
    assert fixed.events[-1][1] == "polish" and len(fixed.sensors) == 2


def test_the_polish_gets_twice_alg1s_densities_less_the_swaps_within_the_cap(monkeypatch):
    """The polish's budget (refinement.refined): twice what Alg. 1 spent, less what the swap spent; with
    `max_evaluations`, what is left of it, and the whole run stays within it."""
    import twin.refinement as refinement
    ev = NPDEEvaluator(patches_region(PATCHES + [(2.0, 2.0)]))
    t = sensor_type(max_count=4)
    result = _result_with(ev, t, _over(t, PATCHES[:2]))
    calls, polished = [], refinement.polished_result

    def spy(evaluator, r, **kw):
        calls.append((r.evaluations, kw["max_evaluations"], kw["cap"]))
        return polished(evaluator, r, **kw)
    monkeypatch.setattr(refinement, "polished_result", spy)
    o = OptimiserSpec(patience=10, gamma=list(STEP))
    for budget, left in ((None, 2000), (3000, 1000)):
        calls.clear()
        out = refinement.refined(ev, dataclasses.replace(result, evaluations=2000),
                                 dataclasses.replace(o, max_evaluations=budget), fleet=[t])
        (swapped, given, cap), = calls  # the polish alone: the fleet is full after the swap, no mend
        assert swapped > 2000 and given == min(2 * left - (swapped - 2000), math.inf if cap is None else cap)
        assert cap == (None if budget is None else budget - swapped)
        assert budget is None or out.evaluations <= budget + 4 * 12  # checked once per generation


# --- robots of one kind and two mounts trading poses (polish.exchanges) ---------------------------------------

def test_two_cameras_of_one_kind_trade_poses_that_no_continuous_move_reaches():
    """A wide camera over a 0.4 m patch and a narrow one (half the field of view, the same density) over a
    0.9 x 1.8 m patch 4 m away, which only the wide one covers whole: the polish alone cannot carry either
    across, the exchange (`exchanges`) puts each over the patch it fits and the polish of it covers both."""
    from twin.placement.polish import exchanges, polished_result
    rng = np.random.default_rng(0)
    small = np.column_stack([rng.uniform(-0.2, 0.2, (200, 2)), np.zeros(200)])
    large = np.column_stack([4.0 + rng.uniform(-0.45, 0.45, 200), rng.uniform(-0.9, 0.9, 200), np.zeros(200)])
    pts = np.vstack([small, large])
    ev = NPDEEvaluator(Region(pts, np.tile([0.0, 0.0, 1.0], (400, 1)), np.full(400, DENSITY), area=1.78))
    box = [(-0.5, -1.5), (4.5, -1.5), (4.5, 1.5), (-0.5, 1.5)]
    wide, narrow = (DownwardCamera2D(c, ((-0.5, -1.5), (4.5, 1.5)), (0.1, 1.6), (1.0, 1.5), box, max_count=1,
                                     name=n) for c, n in ((CAM, "wide"), (Camera(0.010, (10e-6, 10e-6), (20.0, 35.0)),
                                                                          "narrow")))
    layout = [PlacedSensor(wide, np.array([0.0, 0.0, 1.5, 0.0])), PlacedSensor(narrow, np.array([4.0, 0.0, 1.5, 0.0]))]
    (traded,) = exchanges(layout)
    assert [(s.sensor_type.name, s.params[0]) for s in traded] == [("wide", 4.0), ("narrow", 0.0)]
    assert exchanges(layout[:1] + [PlacedSensor(wide, np.array([4.0, 0.0, 1.5, 0.0]))]) == []  # one type: none
    result = _result_with(ev, wide, layout)
    assert result.npde > 0.2  # the narrow camera sees about half the large patch
    out = polished_result(ev, result, max_evaluations=3000, sigma0=STEP, patience=20, contribution_factor=0.25)
    assert out.npde < 0.01 and sorted((s.sensor_type.name, round(s.params[0])) for s in out.sensors) == \
        [("narrow", 0), ("wide", 4)]
    # the polish and its one trade, each may overrun by a generation: 10 candidates of 2 sensors
    assert out.npde == pytest.approx(score_layout(ev, out.sensors))
    assert out.evaluations <= result.evaluations + 2 * 3000 + 2 * 10 * 2
    from twin.placement.polish import polish_layout
    assert polish_layout(ev, layout, sigma0=STEP, patience=20, max_evaluations=3000).npde > 0.2  # alone, it stays
    capped = polished_result(ev, result, max_evaluations=2000, cap=3000, sigma0=STEP, patience=20)
    assert capped.evaluations <= result.evaluations + 3000 + 2 * 10 * 2  # a user's budget holds the trades too
