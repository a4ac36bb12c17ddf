"""Eq. (7)-(11) and the cache that makes one candidate cost one sensor."""
import math

import numpy as np
import pytest

from twin.placement.camera import Camera
from twin.placement.cost import (CachedNetwork, Combination, NPDEEvaluator, Region, Sensor, bounded_error, merged_regions,
                                 combine_max, combine_pnorm, npde, relative_contribution,
                                 satisfies_contribution_constraint)
from twin.placement.species import pose_downward

CAM = Camera(0.010, (10e-6, 10e-6), (40.0, 70.0))


def test_bounded_error_is_relative_shortfall_clipped_to_zero():
    req = np.array([10.0, 10.0, 10.0, 0.0])
    comb = np.array([0.0, 5.0, 20.0, 3.0])
    np.testing.assert_allclose(bounded_error(req, comb), [1.0, 0.5, 0.0, 0.0])


def test_max_and_pnorm_combinations():
    d = np.array([[1.0, 4.0], [3.0, 2.0]])
    np.testing.assert_allclose(combine_max(d), [3.0, 4.0])
    np.testing.assert_allclose(combine_pnorm(d, 1.0), [4.0, 6.0])
    np.testing.assert_allclose(combine_pnorm(d, 2.0), [math.sqrt(10), math.sqrt(20)])
    np.testing.assert_allclose(combine_pnorm(d, math.inf), [3.0, 4.0])


def test_npde_is_mean_error_and_contribution_is_relative():
    assert npde(np.array([0.0, 0.5, 1.0, 0.5])) == pytest.approx(0.5)
    assert relative_contribution(0.6, 0.2) == pytest.approx(0.5)
    assert satisfies_contribution_constraint([0.3, 0.2], 0.2)
    assert not satisfies_contribution_constraint([0.3, 0.1], 0.2)


def region(m=500, seed=0):
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(0, 4, m), rng.uniform(0, 3, m), np.zeros(m)])
    return Region(p, np.tile([0, 0, 1.0], (m, 1)), np.full(m, 3e5), area=12.0)


@pytest.mark.parametrize("combination", [Combination(), Combination(2.0)])
def test_cached_score_equals_full_evaluation(combination):
    ev = NPDEEvaluator(region(), combination=combination)
    rng = np.random.default_rng(1)
    sensors = [Sensor(CAM, pose_downward(*rng.uniform([0, 0, 0.5, 0], [4, 3, 2, 6]))) for _ in range(5)]
    cache = CachedNetwork(ev)
    for k, s in enumerate(sensors):
        cache.set(k, ev.density(s))
    candidate = Sensor(CAM, pose_downward(2.0, 1.5, 1.2, 0.4))
    full = ev.npde(sensors[:2] + [candidate] + sensors[3:])
    assert cache.score(2, ev.density(candidate)) == pytest.approx(full, abs=1e-12)
    assert cache.npde() == pytest.approx(ev.npde(sensors), abs=1e-12)
    contrib = cache.contributions()
    without = ev.npde(sensors[1:])
    assert contrib[0] == pytest.approx(relative_contribution(without, ev.npde(sensors)))


def test_a_sensor_that_sees_nothing_contributes_nothing():
    ev = NPDEEvaluator(region())
    good = Sensor(CAM, pose_downward(2.0, 1.5, 1.4, 0.0))
    far = Sensor(CAM, pose_downward(50.0, 50.0, 1.4, 0.0))
    c = ev.contributions([ev.density(good), ev.density(far)])
    assert c[0] > 0.1 and c[1] == 0.0


def test_required_density_below_zero_is_rejected():
    with pytest.raises(ValueError):
        Region(np.zeros((2, 3)), np.zeros((2, 3)), np.array([1.0, -1.0]))


def test_several_viewers_weigh_by_their_weight_whatever_their_number_of_samples():
    """Eq. (9) with viewer k's samples weighing weight_k / m_k: a network that covers viewer 0 (30 samples)
    fully and viewer 1 (70 samples) not at all scores weight_1 / (weight_0 + weight_1)."""
    def region(m, x):
        p = np.column_stack([np.full(m, x), np.linspace(-0.2, 0.2, m), np.zeros(m)])
        return Region(p, np.tile([0.0, 0.0, 1.0], (m, 1)), np.full(m, 1.0))
    merged = merged_regions([region(30, 0.0), region(70, 50.0)], [3.0, 1.0])
    assert merged.size == 100 and list(np.bincount(merged.viewer)) == [30, 70]
    ev = NPDEEvaluator(merged)
    cam = Camera(focal=1000.0, fov_deg=(60.0, 60.0))
    over_0 = Sensor(cam, pose_downward(0.0, 0.0, 2.0, 0.0))  # sees viewer 0's samples, far above the required 1
    d = ev.density(over_0)
    assert (d[:30] > 1).all() and (d[30:] == 0).all()
    assert ev.npde([over_0]) == pytest.approx(1.0 / 4.0)
    assert merged_regions([merged], [5.0]) is merged  # one region: as it is
