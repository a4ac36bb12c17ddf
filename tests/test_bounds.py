"""The no-overlap bound (placement/bounds.py) on programmes whose optimum is known, and its validity."""
import itertools

import numpy as np
import pytest

from twin.placement.bounds import ball_groups, candidate_poses, max_fusion_bound, no_overlap_bound, sample_scores
from twin.placement.camera import Camera
from twin.placement.cost import Region, bounded_error, combine_max, npde
from twin.placement.species import RobotCamera


def halves(m=100):
    a = np.zeros((2, m))
    a[0, : m // 2] = 1.0
    a[1, m // 2:] = 1.0
    return a


def test_sample_scores_are_one_minus_the_bounded_error():
    required = np.array([2.0, 2.0, 2.0, 0.0])
    density = np.array([0.0, 1.0, 3.0, 5.0])
    assert sample_scores(required, density) == pytest.approx([0.0, 0.5, 1.0, 1.0])
    # every sample, the one that asks for nothing too (eq. 7 gives it no error, so the bound must count it)
    assert 1 - sample_scores(required, density) == pytest.approx(bounded_error(required, density))
    assert 1 - sample_scores(required, np.zeros(4)) == pytest.approx(bounded_error(required, np.zeros(4)))


def test_a_programme_stopped_before_any_solution_gives_no_bound_and_no_robots(monkeypatch):
    import twin.placement.bounds as bounds

    class Stopped:  # what milp returns when its time limit comes before a first solution
        x, fun, status, message, mip_dual_bound = None, None, 1, "time limit", None

    monkeypatch.setattr(bounds, "milp", lambda *a, **k: Stopped())
    r = no_overlap_bound(halves(), [0, 0], [1])
    assert r["bound"] == 0.0 and r["value"] == 1.0 and not r["x"].any() and not r["optimal"]


def test_a_programme_stopped_early_reports_the_dual_bound_not_its_incumbent(monkeypatch):
    import twin.placement.bounds as bounds
    real = bounds.milp

    def stopped(*a, **k):
        res = real(*a, **k)
        res.status, res.fun, res.mip_dual_bound = 1, res.fun + 0.2, res.fun - 0.1  # a worse incumbent, a gap
        return res

    monkeypatch.setattr(bounds, "milp", stopped)
    r = no_overlap_bound(halves(), [0, 0], [1])
    assert r["bound"] == pytest.approx(0.4) and r["value"] == pytest.approx(0.7)


@pytest.mark.parametrize("integer", [True, False])
def test_two_disjoint_footprints_cover_half_each(integer):
    one = no_overlap_bound(halves(), [0, 0], [1], integer=integer)
    assert one["bound"] == pytest.approx(0.5) and one["value"] == pytest.approx(0.5)
    two = no_overlap_bound(halves(), [0, 0], [2], integer=integer)
    assert two["bound"] == pytest.approx(0.0, abs=1e-9) and two["optimal"]


def test_a_group_lets_only_one_of_two_close_candidates_hold_a_robot():
    r = no_overlap_bound(halves(), [0, 0], [2], groups=[np.array([0, 1])])
    assert r["bound"] == pytest.approx(0.5) and r["x"].sum() == pytest.approx(1.0)


def test_overlaps_add_up_so_the_bound_is_below_the_max_combination():
    a = np.full((2, 10), 0.5)  # two half-density footprints on the same samples
    r = no_overlap_bound(a, [0, 0], [2])
    assert r["bound"] == pytest.approx(0.0, abs=1e-9)  # the bound adds them ...
    assert npde(1 - combine_max(a)) == pytest.approx(0.5)  # ... eq. (8) does not: 0.5 <= the true NPDE


def test_the_integer_bound_is_the_best_layout_of_the_summed_scores_and_below_every_layout():
    rng = np.random.default_rng(3)
    a = np.where(rng.random((7, 40)) < 0.3, rng.uniform(0.2, 1.0, (7, 40)), 0.0)
    type_of, counts = np.array([0, 0, 0, 0, 1, 1, 1]), np.array([2, 1])
    groups = [np.array([0, 1])]
    r = no_overlap_bound(a, type_of, counts, groups=groups)
    lp = no_overlap_bound(a, type_of, counts, groups=groups, integer=False)
    layouts = [c for n in range(1, 4) for c in itertools.combinations(range(7), n)
               if all(np.sum(type_of[list(c)] == t) <= counts[t] for t in range(2)) and not {0, 1} <= set(c)]
    summed = min(1 - np.minimum(1, a[list(c)].sum(axis=0)).mean() for c in layouts)
    maxed = min(npde(1 - combine_max(a[list(c)])) for c in layouts)
    assert r["bound"] == pytest.approx(summed, abs=2e-3)  # HiGHS stops at a relative gap of 1e-3
    assert lp["bound"] <= r["bound"] + 1e-9 <= maxed + 1e-9


def test_under_eq_8_two_footprints_on_the_same_samples_do_not_add_up():
    a = np.full((2, 10), 0.5)  # the case above: max-fusion's bound is eq. (8)'s true 0.5, not 0
    r = max_fusion_bound(a, [0, 0], [2])
    assert r["bound"] <= 0.5 + 1e-9 and r["bound"] == pytest.approx(0.5, abs=1e-3) and r["optimal"]
    assert r["value"] == pytest.approx(0.5)


def test_the_max_fusion_bound_keeps_robots_apart():
    a = np.array([[1, 1, 0, 0], [0, 0, 1, 1], [0.5, 0.5, 0.5, 0.5]])
    assert max_fusion_bound(a, [0, 0, 0], [2])["bound"] == pytest.approx(0.0, abs=1e-3)  # 0 and 1 cover all
    r = max_fusion_bound(a, [0, 0, 0], [2], groups=[np.array([0, 1])])  # ... but cannot both hold a robot
    assert r["bound"] <= 0.25 + 1e-9 and r["bound"] == pytest.approx(0.25, abs=1e-3)
    assert sorted(r["x"]) in ([0, 2], [1, 2]) and r["value"] == pytest.approx(0.25)


@pytest.mark.parametrize("seed", range(6))
def test_the_max_fusion_bound_is_below_every_layout_and_the_greedy_layout_above_the_best(seed):
    rng = np.random.default_rng(seed)
    a = np.where(rng.random((8, 30)) < 0.4, rng.uniform(0.1, 1.0, (8, 30)), 0.0)
    w = rng.uniform(0.5, 2.0, 30)
    type_of, counts, groups = np.array([0, 0, 0, 0, 0, 1, 1, 1]), np.array([2, 2]), [np.array([0, 1, 5])]
    layouts = [c for n in range(1, 5) for c in itertools.combinations(range(8), n)
               if all(np.sum(type_of[list(c)] == t) <= counts[t] for t in range(2)) and len(set(c) & {0, 1, 5}) <= 1]
    best = min(npde(1 - combine_max(a[list(c)]), w) for c in layouts)
    r = max_fusion_bound(a, type_of, counts, w, groups=groups)
    assert r["bound"] <= best + 1e-9 and best <= r["value"] + 1e-9
    assert r["value"] == pytest.approx(npde(1 - combine_max(a[r["x"]]), w))
    # tight enough to matter: the additive bound is 0.07-0.16 below the best layout on these instances
    assert best - r["bound"] < 0.03 and r["bound"] > no_overlap_bound(a, type_of, counts, w, groups=groups)["bound"]


def test_ball_groups_join_close_pairs_and_never_far_ones():
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 3, (200, 2))
    groups = ball_groups(p, 0.5)
    together = set()
    for g in groups:
        together |= {(int(i), int(j)) for i in g for j in g if i < j}
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    i, j = np.triu_indices(len(p), 1)
    assert all(d[a, b] < 0.5 for a, b in together)  # a group never holds two robots that could both stand
    close = [(a, b) for a, b in zip(i, j) if d[a, b] < (1 - 0.125 * np.sqrt(2)) * 0.5]
    assert close and all((a, b) in together for a, b in close)


def test_keep_apart_groups_hold_robots_too_close_to_stand_together_and_nothing_else():
    from pathlib import Path
    from types import SimpleNamespace
    from twin.pipeline3d import KeepApart
    from twin.scenario import load_scenario
    rule = KeepApart(load_scenario(Path(__file__).parents[1] / "scenarios/building.yaml"))
    ground, aerial = SimpleNamespace(kind="ground"), SimpleNamespace(kind="aerial")
    poses = [(ground, np.array([0.0, 0.0, 0.0])), (ground, np.array([0.1, 0.0, 1.0])),
             (ground, np.array([2.0, 0.0, 0.0])), (aerial, np.array([0.0, 0.0, 1.0, 0.0])),
             (aerial, np.array([0.0, 0.05, 1.05, 2.0])), (aerial, np.array([0.0, 0.0, 2.5, 0.0]))]
    pairs = {tuple(sorted((int(a), int(b)))) for g in rule.conflict_groups(poses) for a in g for b in g if a != b}
    assert pairs == {(0, 1), (3, 4)}
    for a, b in pairs:  # every grouped pair breaks the rule itself
        assert not rule.kinds_apart(poses[a][0].kind, poses[a][1], poses[b][0].kind, poses[b][1])


def _off_normal_deg(spread_deg: float, n: int = 400):
    """Aimed candidates of a ground Kinect (its minimum range cut to 0.1 m, so that no stand-off is clipped) at a
    sample on the wall x = 0 (normal +x, 0.5 Mpx/m², reach 0.75 m): the aimed poses' angles off the normal (deg),
    their distances to the sample, and their share of the candidates."""
    kinect = Camera(531.0, (1.0, 1.0), (62.0, 48.0), (0.1, 5.0))
    t = RobotCamera(name="ground", kind="ground", camera=kinect, X_BC=np.eye(4), xy_bounds=((-5, -5), (5, 5)),
                    max_count=1)
    region = Region(np.array([[0.0, 0.0, 0.45]]), np.array([[1.0, 0.0, 0.0]]), np.array([5e5]))
    rng = np.random.default_rng(3)
    q = np.array([q for _, q in candidate_poses([t], region, rng, n, spread=np.radians(spread_deg))])
    facing = np.abs((q[:, 2] - np.arctan2(-q[:, 1], -q[:, 0]) + np.pi) % (2 * np.pi) - np.pi)
    aimed = q[facing < 1e-9]  # an aimed pose faces its sample; the fifth drawn at random does not
    return (np.degrees(np.abs(np.arctan2(aimed[:, 1], aimed[:, 0]))), np.hypot(aimed[:, 0], aimed[:, 1]),
            len(aimed) / len(q))


def test_aimed_candidates_stand_off_the_normal_only_as_far_as_the_spread_allows():
    on, r_on, share_on = _off_normal_deg(0.0)
    off, r_off, share_off = _off_normal_deg(60.0)
    assert 0.7 < share_on < 0.9 and 0.7 < share_off < 0.9  # four in five aimed
    # along the normal, only the sideways jitter (σ = 0.045 m at 0.37-0.68 m) turns the line of sight
    assert np.percentile(on, 95) < 15
    # with 60° of spread the angles fill it: a third beyond 30°, hardly any beyond 65° (the jitter again)
    assert np.mean(off > 30) > 0.3 and np.mean(off > 65) < 0.05
    # oblique stands come closer: the reach times sqrt(cos), about 0.77 of it at 45-60°
    assert np.median(r_off[off > 45]) < 0.9 * np.median(r_on)
    with pytest.raises(ValueError, match="spread"):
        _off_normal_deg(90.0, n=5)
