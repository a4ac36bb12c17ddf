"""twin.motion: planning through an occupancy map, trapezoid trajectories, deconfliction by start delays."""
import math
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from twin.motion.collision import MapWorld, close_voxels, drop_isolated_voxels, merge_voxels, voxel_boxes
from twin.motion.deconflict import min_separation, prioritised_schedule, robot_distance
from twin.motion.planner import PlanningStats, plan_path
from twin.motion.trajectory import braking_trajectory, trapezoid_trajectory, wrap_angle
from twin.plant.bodies import ROBOT_RADIUS

RES = 0.1
ROOT = Path(__file__).resolve().parents[1]

# A wall across the room (y in [-0.08, 0.07]: off the voxel grid, so the voxels over-cover it) with a doorway
# x in [-0.63, 0.57] up to z = 1.6; the wall reaches the top of the bounds, so aerial robots need the door too.
WALL_BOXES = [((-3.5, -0.08, 0.0), (-0.63, 0.07, 2.5)), ((0.57, -0.08, 0.0), (3.5, 0.07, 2.5)),
              ((-0.63, -0.08, 1.6), (0.57, 0.07, 2.5))]
CLOSED_WALL = [((-3.5, -0.08, 0.0), (3.5, 0.07, 2.5))]
BOUNDS = dict(bounds_lo=[-3.4, -3.4, 0.0], bounds_hi=[3.4, 3.4, 2.5])


def voxelise_boxes(boxes, res=RES):
    """Centres of every cell overlapping one of the solid boxes, plus the floor layer an OctoMap marks for the
    surface z = 0 (keys z = 0, centres z = res / 2)."""
    keys = []
    for lo, hi in boxes:
        k_lo = np.floor(np.array(lo) / res + 1e-6).astype(int)
        k_hi = np.ceil(np.array(hi) / res - 1e-6).astype(int)
        axes = [np.arange(a, b) for a, b in zip(k_lo, k_hi)]
        keys.append(np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3))
    i, j = np.meshgrid(np.arange(-35, 35), np.arange(-35, 35), indexing="ij")
    keys.append(np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size, int)]))
    return (np.unique(np.concatenate(keys), axis=0) + 0.5) * res


def point_box_distance(p, lo, hi):
    """(N,) Euclidean distance from points p (N, 3) to a solid axis-aligned box (0 inside)."""
    return np.linalg.norm(np.maximum(np.maximum(np.array(lo) - p, p - np.array(hi)), 0.0), axis=1)


def true_clearance(kind, Q, boxes):
    """(N,) distance from the robot's true shape to the true boxes (and, for aerial robots, the floor z = 0).
    A ground cylinder and a box are both (planar set) x (z interval), so their distance separates exactly."""
    Q = np.asarray(Q)
    if kind == "aerial":
        d = [Q[:, 2] - 0.3]
        d += [point_box_distance(Q[:, :3], lo, hi) - 0.3 for lo, hi in boxes]
        return np.min(d, axis=0)
    d = [np.full(len(Q), np.inf)]
    for lo, hi in boxes:
        if hi[2] <= 1e-9:  # the floor it drives on
            continue
        p = np.column_stack([Q[:, :2], np.zeros(len(Q))])
        d_xy = point_box_distance(p, (lo[0], lo[1], 0), (hi[0], hi[1], 0))
        d_z = max(lo[2] - 0.5, 0.0)
        inside = (d_xy < 0.2) & (d_z == 0.0)
        d.append(np.where(inside, d_xy - 0.2, np.hypot(np.maximum(d_xy - 0.2, 0.0), d_z)))
    return np.min(d, axis=0)


def sdf_boxes(path):
    """(lo, hi) of every axis-aligned <collision> box of an SDF model welded at the origin."""
    boxes = []
    for c in ET.parse(path).getroot().iter("collision"):
        size = c.find("geometry/box/size")
        if size is None:
            continue
        xyz = np.array(c.find("pose").text.split()[:3], float)
        half = np.array(size.text.split(), float) / 2
        boxes.append((tuple(xyz - half), tuple(xyz + half)))
    return boxes


@pytest.fixture(scope="module")
def door_world():
    return MapWorld(voxelise_boxes(WALL_BOXES), RES, **BOUNDS)


# --- voxels -> boxes -------------------------------------------------------------------------------------------

def test_merged_boxes_cover_exactly_the_voxels_with_fewer_boxes():
    rng = np.random.default_rng(3)
    blobs = [rng.integers(-5, 5, 3) + np.stack(np.meshgrid(*[np.arange(n) for n in rng.integers(1, 6, 3)],
                                                            indexing="ij"), -1).reshape(-1, 3) for _ in range(20)]
    ijk = np.unique(np.concatenate(blobs), axis=0)
    lo, hi = merge_voxels(ijk)
    cells = np.concatenate([np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(l, h)], indexing="ij"),
                                     -1).reshape(-1, 3) for l, h in zip(lo, hi)])
    assert len(cells) == len(ijk)  # disjoint boxes ...
    assert {tuple(c) for c in cells} == {tuple(c) for c in ijk}  # ... covering exactly the voxels
    assert len(lo) < len(ijk) / 3
    # a solid slab of voxels is one box, centred on the slab, whatever the grid origin
    g = np.stack(np.meshgrid(np.arange(30), np.arange(2), np.arange(25), indexing="ij"), -1).reshape(-1, 3)
    p_WB, size = voxel_boxes((g + 0.5) * RES + [0.013, 0.0, 0.0], RES)
    np.testing.assert_allclose(p_WB, [[1.513, 0.1, 1.25]], atol=1e-9)
    np.testing.assert_allclose(size, [[3.0, 0.2, 2.5]], atol=1e-9)


def test_closing_fills_gaps_no_robot_fits_through_and_keeps_wider_ones():
    def slab(x0, x1):  # a wall x in [x0, x1] (cells), y, z in [0, 9]
        g = np.stack(np.meshgrid(np.arange(x0, x1 + 1), np.arange(10), np.arange(10), indexing="ij"), -1)
        return g.reshape(-1, 3)
    narrow = close_voxels(np.concatenate([slab(0, 3), slab(6, 9)]))  # 2-voxel gap: filled
    assert len(narrow) == 10 * 10 * 10
    wide = close_voxels(np.concatenate([slab(0, 3), slab(7, 9)]))  # 3-voxel gap: kept
    assert len(wide) == 7 * 10 * 10
    speck = np.concatenate([slab(0, 3), [[20, 20, 20]]])
    assert len(drop_isolated_voxels(speck)) == 4 * 10 * 10


def test_floor_voxels_block_aerial_robots_but_not_ground_robots(door_world):
    assert door_world.free("ground", [-2.0, -2.0, 1.0])  # standing on the floor layer
    assert not door_world.free("ground", [-2.0, 0.0])  # inside the wall
    assert not door_world.free("aerial", [-2.0, -2.0, 0.3, 0.0])  # the floor layer
    assert door_world.free("aerial", [-2.0, -2.0, 1.0])
    ok = door_world.free_many("aerial", [[0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [-2.0, -2.0, 0.45]])
    assert ok.tolist() == [True, False, False]  # door / lintel / within clearance of the floor voxels


# --- planning --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind,start,goal", [("ground", [-1.5, -2.0, 0.3], [2.0, 2.0, 0.0]),
                                             ("aerial", [-1.5, -2.0, 1.0, 0.0], [2.0, 2.0, 1.8, 0.0])])
def test_planned_trajectory_keeps_clearance_from_the_true_wall(door_world, kind, start, goal):
    clearance = 0.1
    stats = PlanningStats()
    path = plan_path(door_world, kind, start, goal, clearance=clearance, rng=np.random.default_rng(0),
                     stats=stats)
    assert path is not None and stats.result == "roadmap"
    np.testing.assert_allclose(path[0], start[:len(path[0])])
    np.testing.assert_allclose(path[-1], goal[:len(path[0])])
    traj = trapezoid_trajectory(path, v_max=0.5, a_max=0.5, yaw_start=start[-1], yaw_goal=goal[-1],
                                yaw_rate_max=1.0)
    ts = np.arange(traj.start_time(), traj.end_time(), 0.02 / 0.5)  # ≤ 2 cm of travel between samples
    Q = traj.values(np.append(ts, traj.end_time()))
    d = true_clearance(kind, Q, WALL_BOXES)
    assert d.min() > 0 and d.min() >= clearance - RES
    assert d.min() < 0.5  # it did go through the doorway, not around an open end
    # the same rng gives the same path
    again = plan_path(door_world, kind, start, goal, clearance=clearance, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(np.array(again), np.array(path))


@pytest.mark.parametrize("kind,start,goal", [("ground", [-1.0, -2.0], [1.0, 2.0]),
                                             ("aerial", [-1.0, -2.0, 1.0], [1.0, 2.0, 1.0])])
def test_goal_behind_a_closed_wall_gives_none(kind, start, goal):
    world = MapWorld(voxelise_boxes(CLOSED_WALL), RES, **BOUNDS)
    stats = PlanningStats()
    t = time.perf_counter()
    path = plan_path(world, kind, start, goal, clearance=0.1, rng=np.random.default_rng(1), samples=300,
                     rounds=2, stats=stats)
    assert path is None and stats.result == "no path"
    assert time.perf_counter() - t < 10
    # a goal inside the wall: None at once
    assert plan_path(world, kind, start, [0.0, 0.0, 1.0][:len(goal)], clearance=0.1,
                     rng=np.random.default_rng(1)) is None


def test_a_narrow_gap_the_roadmap_misses_is_found_on_the_lattice():
    # a wall with a 0.9 m gap: the robot (0.4 m) with 0.1 m clearance each side fits, with a voxel to spare
    gap_wall = [((-3.5, -0.08, 0.0), (-0.45, 0.07, 2.5)), ((0.45, -0.08, 0.0), (3.5, 0.07, 2.5))]
    world = MapWorld(voxelise_boxes(gap_wall), RES, **BOUNDS)
    start, goal = [-2.0, -2.0, 0.0], [2.0, 2.0, 0.0]
    stats = PlanningStats()
    path = plan_path(world, "ground", start, goal, clearance=0.1, rng=np.random.default_rng(0), samples=20,
                     rounds=1, stats=stats)  # 20 samples over 46 m² find no way through
    assert path is not None and stats.result == "lattice"
    traj = trapezoid_trajectory(path, v_max=0.5, a_max=0.5, yaw_start=0.0, yaw_goal=0.0, yaw_rate_max=1.0)
    Q = traj.values(np.append(np.arange(0.0, traj.end_time(), 0.04), traj.end_time()))
    assert true_clearance("ground", Q, gap_wall).min() >= 0.1 - RES  # through the gap, clear of its sides
    np.testing.assert_allclose(path[-1], goal[:2])


def test_a_lattice_one_row_high_still_joins_its_ends(door_world):
    from twin.motion.planner import lattice_path
    start, goal = np.array([-2.0, -2.0]), np.array([2.0, -2.0])
    path = lattice_path(door_world, "ground", start, goal, [-2.0, -2.0], [2.0, -2.0], RES)  # a single row
    assert path is not None and np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert all(abs(p[1] + 2.0) < 1e-9 for p in path)


def test_a_start_within_the_clearance_is_left_by_the_shortest_straight_move(door_world):
    start = np.array([-2.0, -0.35])  # 0.07 m from the wall's voxels: inside the 0.1 m clearance
    assert not door_world.free("ground", start)
    stats = PlanningStats()
    path = plan_path(door_world, "ground", start, [-2.0, -2.0], clearance=0.1, rng=np.random.default_rng(0),
                     stats=stats)
    assert path is not None and 0 < stats.escape_m <= 0.1
    assert door_world.free_many("ground", np.array(path[1:])).all()
    assert path[1][1] < start[1]  # pushed away from the wall


# --- trajectories ----------------------------------------------------------------------------------------------

def test_trapezoid_trajectory_respects_limits_stops_at_vertices_and_faces_its_way():
    P = [np.array(p) for p in ([0.0, 0.0], [2.0, 0.0], [2.0, 0.3], [-1.0, 1.0])]
    v_max, a_max, w_max = 0.5, 0.4, 1.0
    traj = trapezoid_trajectory(P, v_max=v_max, a_max=a_max, yaw_start=0.5, yaw_goal=-3.0, yaw_rate_max=w_max,
                                t0=1.0)
    h = 1e-3
    ts = np.arange(traj.start_time(), traj.end_time() + h, h)
    Q = traj.values(ts)
    V = np.diff(Q, axis=0) / h
    speed = np.linalg.norm(V[:, :2], axis=1)
    assert speed.max() <= v_max * (1 + 1e-6) and speed.max() > 0.99 * v_max  # the 2 m leg reaches v_max
    A = np.diff(Q[:, :2], 2, axis=0) / h**2
    assert np.linalg.norm(A, axis=1).max() <= a_max * (1 + 1e-6)
    assert np.abs(V[:, 2]).max() <= w_max * (1 + 1e-6)
    # never turning while driving, and driving forward: heading = yaw
    moving = speed > 1e-3
    assert np.abs(V[moving, 2]).max() < 1e-6
    heading = np.arctan2(V[moving, 1], V[moving, 0])
    assert np.abs(wrap_angle(heading - Q[1:][moving, 2])).max() < 1e-3
    # at rest at every vertex (turns happen there), and at rest at both ends
    dq = traj.polynomial.derivative(1)
    at_vertex = 0
    for t in traj.polynomial.get_segment_times():
        if min(np.linalg.norm(traj.value(t)[:2] - v) for v in P) < 1e-9:
            assert np.linalg.norm(dq.value(t)[:2]) < 1e-9
            at_vertex += 1
    assert at_vertex >= 2 * len(P)
    assert np.linalg.norm(dq.value(traj.start_time())) < 1e-9 and np.linalg.norm(dq.value(traj.end_time())) < 1e-9
    # ends at the goal, holds start before t0 and goal after the end
    np.testing.assert_allclose(traj.value(traj.end_time() + 5)[:2], P[-1], atol=1e-12)
    assert abs(wrap_angle(traj.value(traj.end_time())[2] + 3.0)) < 1e-9
    np.testing.assert_allclose(traj.value(0.0), [0.0, 0.0, 0.5])
    assert traj.start_time() == 1.0
    assert traj.length() == pytest.approx(2.0 + 0.3 + math.hypot(3.0, 0.7))
    late = traj.delayed(2.5)
    np.testing.assert_allclose(late.value(4.0), traj.value(1.5))


def test_turns_take_the_short_way_across_pi():
    # facing +3.0 rad, the segment heads to -3.0 rad: 0.28 rad counter-clockwise, not 6 rad clockwise
    u = np.array([math.cos(-3.0), math.sin(-3.0)])
    traj = trapezoid_trajectory([[0, 0], u], v_max=1.0, a_max=1.0, yaw_start=3.0, yaw_goal=-3.0,
                                yaw_rate_max=1.0)
    yaw = traj.values(np.linspace(traj.start_time(), traj.end_time(), 2000))[:, 2]
    assert yaw.min() >= 3.0 - 1e-9 and yaw.max() <= 2 * math.pi - 3.0 + 1e-9
    aerial = trapezoid_trajectory([[0, 0, 1], [0, 0, 2]], v_max=1.0, a_max=1.0, yaw_start=1.0, yaw_goal=1.0,
                                  yaw_rate_max=1.0)
    assert aerial.kind == "aerial" and aerial.duration() == pytest.approx(2.0)  # climbs without turning


# --- deconfliction ---------------------------------------------------------------------------------------------

def test_robot_distance_analytic_cases():
    assert robot_distance("ground", [0, 0, 0], "ground", [1, 0, 2]) == pytest.approx(0.6)
    assert robot_distance("aerial", [0, 0, 1.2], "ground", [0, 0]) == pytest.approx(1.2 - 0.5 - 0.3)
    assert robot_distance("ground", [0, 0], "aerial", [1, 0, 0.25, 0]) == pytest.approx(1 - 0.2 - 0.3)
    assert robot_distance("ground", [0, 0], "aerial", [0.5, 0, 0.9]) == pytest.approx(0.5 - 0.3)  # top rim
    assert robot_distance("aerial", [0, 0, 1], "aerial", [0, 0.8, 1]) == pytest.approx(0.2)
    assert robot_distance("ground", [0, 0], "ground", [0, 0]) == pytest.approx(-0.4)
    assert robot_distance("ground", [0, 0], "aerial", [0, 0, 0.35]) < -0.3  # centre inside the cylinder


def _straight(a, b, **kw):
    return trapezoid_trajectory([np.array(a, float), np.array(b, float)], v_max=0.5, a_max=0.5,
                                yaw_start=math.atan2(b[1] - a[1], b[0] - a[0]), yaw_goal=0.0, yaw_rate_max=1.0,
                                **kw)


def test_crossing_robots_keep_the_margin_after_scheduling():
    trajs = {"A": _straight([-2, 0], [2, 0]), "B": _straight([0, -2], [0, 2]),
             "C": _straight([-2, -2, 1.3], [2, 2, 1.3])}  # the drone passes well above both
    kinds = {"A": "ground", "B": "ground", "C": "aerial", "S": "ground"}
    static = {"S": [3.0, -3.0, 0.0]}
    before, _ = min_separation(trajs, kinds, static, dt=0.05)
    assert before < 0  # they would collide in the middle
    margin = 0.2
    out, failed = prioritised_schedule(trajs, kinds, static, margin=margin, dt=0.05)
    assert failed == []
    after, _ = min_separation(out, kinds, static, dt=0.02)
    assert after >= margin - 1e-3  # sampled more finely than it was scheduled
    assert out["A"].start_time() == 0.0 and out["B"].start_time() > 0.0
    assert out["C"].start_time() == 0.0  # 1.3 - 0.5 - 0.3 = 0.5 m above the ground robots: no wait


def test_a_robot_that_no_delay_can_save_stays_put_and_is_reported():
    # B moves along the line A drives through: whenever A passes, B is somewhere on it
    trajs = {"A": _straight([-2, 0], [2, 0]), "B": _straight([0, 0], [1, 0]), "C": _straight([0, 1], [0, 3])}
    kinds = {"A": "ground", "B": "ground", "C": "ground"}
    out, failed = prioritised_schedule(trajs, kinds, {}, margin=0.2, max_delay=20.0)
    assert failed == ["B"]
    np.testing.assert_allclose(out["B"].value(100.0)[:2], [0, 0])
    # C starts 1 m from B's hold (0.6 m gap) and drives away: scheduled at once
    assert out["C"].start_time() == 0.0


# --- the museum of scenarios/museum.yaml -----------------------------------------------------------------------

def test_museum_paths_across_the_room_keep_clear_of_the_true_boxes():
    from twin.perception.quality import voxelise_triangles
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / "museum.yaml"), seed=0)
    occ = (voxelise_triangles(problem.V, problem.F, RES) + 0.5) * RES  # surface voxels of the true triangles
    truth = sdf_boxes(ROOT / "models" / "museum" / "museum.sdf")
    t = time.perf_counter()
    world = MapWorld(occ, RES, bounds_lo=[-3.9, -2.9, 0.0], bounds_hi=[3.9, 2.9, 3.0])
    report = [f"{len(occ)} voxels"]
    for kind, start, goal in [("ground", [-3.0, -2.3, 0.0], [3.0, 2.3, 1.5]),  # behind the bench
                              ("aerial", [1.0, -2.3, 1.0, 1.57], [-3.3, 2.3, 1.2, 0.0])]:  # line hits the plinth
        stats = PlanningStats()
        path = plan_path(world, kind, start, goal, clearance=0.1, rng=np.random.default_rng(0), stats=stats,
                         z_bounds=(0.5, 3.0))
        assert path is not None and stats.result == "roadmap", (kind, stats)
        traj = trapezoid_trajectory(path, v_max=0.5, a_max=0.5, yaw_start=start[-1], yaw_goal=goal[-1],
                                    yaw_rate_max=1.0)
        Q = traj.values(np.append(np.arange(0.0, traj.end_time(), 0.04), traj.end_time()))
        d = true_clearance(kind, Q, truth)
        assert d.min() >= 0.1 - RES
        # the exact check on the twin's own geometry agrees: every move between samples (<= 2 cm) keeps the
        # body 0.1 m - one voxel clear
        need = ROBOT_RADIUS[kind] + 0.1 - RES
        assert all(problem.checker.swept_free(kind, a, b, need=need) for a, b in zip(Q[:-1], Q[1:]))
        report.append(f"{kind}: {world.num_boxes(kind)} boxes, build {stats.build_s:.2f} s, plan "
                      f"{stats.total_s - stats.build_s:.2f} s ({stats.nodes} nodes, {len(path)} vertices, "
                      f"{traj.length():.1f} m, true clearance {d.min():.2f} m)")
    print("museum: " + "; ".join(report) + f"; total {time.perf_counter() - t:.2f} s")


def test_reordering_lets_a_robot_in_the_way_leave_first():
    # B stands on A's path and needs 3 s to turn round before it leaves: A, first, would run into it
    b = trapezoid_trajectory([np.array([1.5, 0.0]), np.array([1.5, 2.0])], v_max=0.5, a_max=0.5,
                             yaw_start=-math.pi / 2, yaw_goal=0.0, yaw_rate_max=1.0)
    trajs = {"A": _straight([0, 0], [3, 0]), "B": b}
    kinds = {"A": "ground", "B": "ground"}
    _, failed = prioritised_schedule(trajs, kinds, {}, margin=0.2)
    assert failed == ["B"]
    out, failed = prioritised_schedule(trajs, kinds, {}, margin=0.2, reorder=True)
    assert failed == [] and out["B"].start_time() == 0.0 and out["A"].start_time() > 0.0
    assert min_separation(out, kinds, {}, dt=0.02)[0] >= 0.2 - 1e-3


def test_keep_apart_needs_the_margin_and_pushes_straight_out_to_it():
    from types import SimpleNamespace

    from twin.pipeline3d import KeepApart
    from twin.scenario import load_scenario
    scenario = load_scenario(ROOT / "scenarios" / "museum.yaml")  # margin 0.15 (the default), clearances 0.1
    keep = KeepApart(scenario, extra=0.05)
    g, a = SimpleNamespace(kind="ground"), SimpleNamespace(kind="aerial")
    assert keep.need("ground", "aerial") == pytest.approx(0.2)
    q_b = np.array([1.0, 1.0, 0.0])
    assert keep(g, np.array([1.61, 1.0, 0.0]), g, q_b) and not keep(g, np.array([1.59, 1.0, 0.0]), g, q_b)
    q = keep.push(g, np.array([1.0, 1.3, 2.0]), g, q_b)  # 0.3 m from the other centre: 0.6 m needed
    assert np.allclose(q, [1.0, 1.601, 2.0]) and keep(g, q, g, q_b)
    q = keep.push(a, np.array([0.0, 0.0, 1.2, 0.5]), a, np.array([0.0, 0.0, 1.0, 0.0]))  # aerial: in 3D
    assert np.allclose(q, [0.0, 0.0, 1.0 + 0.801, 0.5])
    q = keep.push(a, np.array([0.1, 0.0, 0.3, 0.0]), g, q_b)  # a sphere beside a cylinder: horizontally
    assert keep(a, q, g, q_b) and q[2] == 0.3


def test_keep_apart_against_many_robots_at_once_is_the_pairwise_rule():
    from types import SimpleNamespace

    from twin.placement.apart import apart_mask, close_pairs
    from twin.pipeline3d import KeepApart
    from twin.scenario import load_scenario
    keep = KeepApart(load_scenario(ROOT / "scenarios" / "museum.yaml"))
    kinds = [SimpleNamespace(kind="ground"), SimpleNamespace(kind="aerial")]
    rng = np.random.default_rng(4)
    for _ in range(50):  # robots within a metre or so of each other: about half too close
        poses = [(kinds[k], np.r_[rng.normal(0.0, 0.5, 2), rng.uniform(0.3, 1.5), rng.uniform(0, 6.3)])
                 for k in rng.integers(2, size=8)]
        t, q = poses[0]
        pairwise = [keep(t, q, o, p) for o, p in poses[1:]]
        assert apart_mask(keep, t, q, poses[1:]).tolist() == pairwise
        assert apart_mask(lambda *a: keep(*a), t, q, poses[1:]).tolist() == pairwise  # a hook without `mask`
        assert close_pairs([t for t, _ in poses], [q for _, q in poses], keep) == sum(
            not keep(*poses[i], *poses[j]) for i in range(8) for j in range(i + 1, 8))


def test_standing_robots_are_exact_shapes_kept_at_the_margin():
    # a ground robot stands at the origin, an aerial one at (0, 3, 1.5); grown 0.05 m with 0.1 m of padding, a
    # moving robot keeps 0.15 m from their bodies: robot_distance decides, to the centimetre
    bodies = [("ground", [0.0, 0.0, 0.0], {"ground": 0.05, "aerial": 0.05}), ("aerial", [0.0, 3.0, 1.5], 0.05)]
    world = MapWorld(np.zeros((0, 3)), RES, bodies=bodies, clearance=0.1, **BOUNDS)
    for kind, q_body, body_kind, probes in [
            ("ground", [0.0, 0.0, 0.0], "ground", [[0.56, 0.0, 0.0], [0.54, 0.0, 0.0], [0.4, 0.4, 0.0]]),
            ("aerial", [0.0, 3.0, 1.5, 0.0], "aerial", [[0.0, 3.76, 1.5, 0.0], [0.0, 3.74, 1.5, 0.0]]),
            ("aerial", [0.0, 0.0, 0.0], "ground", [[0.0, 0.0, 0.96, 0.0], [0.0, 0.0, 0.94, 0.0]])]:
        for q in probes:
            gap = robot_distance(kind, q, body_kind, q_body)
            assert world.free(kind, q) == (gap > 0.15), (kind, q, gap)


@pytest.mark.parametrize("t, distance", [(3.0, 0.4**2 / (2 * 0.5)),  # cruising at 0.4 m/s: v²/(2a) = 0.16 m
                                         (0.3, None), (10.2, None)])  # accelerating; braking already
def test_braking_stops_on_the_path_within_the_limits(t, distance):
    tr = trapezoid_trajectory([np.array([0.0, 0.0]), np.array([4.0, 0.0])], v_max=0.4, a_max=0.5, yaw_start=0.0,
                              yaw_goal=0.0, yaw_rate_max=math.radians(90))
    b = braking_trajectory(tr, t, 0.5)
    ts = np.arange(b.start_time(), b.end_time() + 1e-9, 0.005)
    Q = b.values(ts)
    v = np.diff(Q[:, 0]) / 0.005
    assert np.allclose(Q[0], tr.value(t)) and np.allclose(Q[:, 1:], 0.0)  # from where it is, along the path
    assert np.all(v >= -1e-9) and v.max() <= 0.4 + 1e-6 and abs(v[-1]) < 0.01  # forward, to rest
    assert np.abs(np.diff(v) / 0.005).max() <= 0.5 * 1.05  # the deceleration limit holds
    if distance is not None:
        assert Q[-1, 0] - Q[0, 0] == pytest.approx(distance, rel=0.02)
    if t == 10.2:  # already braking to the end of the segment: that is the stop
        assert np.allclose(Q[-1], [4.0, 0.0, 0.0], atol=1e-6)
    assert braking_trajectory(tr, tr.end_time() + 1.0, 0.5).polynomial is None  # at rest: it holds


def test_trapezoids_over_tiny_steps_and_wound_yaws_always_build_and_end_at_the_goal():
    # a closed-loop run once stopped on "Times must be in increasing order". Knots a rounding would put at or
    # before the last one are dropped.
    # a segment a hair longer than v²/a has a cruise too short to move a break time at t ~ 1e2-1e4 s
    for t0 in (0.0, 78.3, 1e4):
        traj = trapezoid_trajectory([[0, 0], [0.32 + 1e-15, 0]], v_max=0.4, a_max=0.5, yaw_start=0.0, yaw_goal=0.0,
                                    yaw_rate_max=1.57, t0=t0)
        assert traj.value(traj.end_time())[0] == pytest.approx(0.32) and traj.end_time() == pytest.approx(t0 + 1.6)
    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(1, 5))
        P = np.cumsum(rng.choice([0.0, 1e-10, 1e-9, 2e-9, 1e-6, 0.01, 0.5], size=(n, 2)) *
                      rng.choice([-1, 1], size=(n, 2)), axis=0)
        yaw0 = float(rng.choice([0.0, 6.66, -12.5])) + float(rng.choice([0.0, 1e-10, 1e-9, 1e-6]))
        goal = float(rng.choice([0.0, 0.38, 6.2831853]))
        traj = trapezoid_trajectory(list(P), v_max=0.4, a_max=0.5, yaw_start=yaw0, yaw_goal=goal,
                                    yaw_rate_max=1.57, t0=float(rng.choice([0.0, 78.3, 1e4])))
        end = traj.value(traj.end_time())
        np.testing.assert_allclose(end[:2], P[-1], atol=1e-9)
        assert abs(wrap_angle(end[-1] - goal)) < 1e-6


def test_the_map_check_is_exact_for_a_drone_and_a_ground_robot_against_voxels():
    """The planning world's check, against analytic distances: a drone's sphere (r + clearance) touches a voxel
    cube when the point-to-box distance is below that; a ground robot's grown cylinder, when the voxel's z range
    meets the cylinder's and the circle meets the voxel's square. 1 mm either side of the boundary is left out."""
    from twin.motion.collision import AERIAL_RADIUS, GROUND_HEIGHT, GROUND_RADIUS
    rng = np.random.default_rng(4)
    res, pad = 0.1, 0.12  # the grown cylinder's top (0.62 m) off the voxel grid: no face-to-face contact
    centres = (np.floor(rng.uniform([-1, -1, 0.1], [1, 1, 1.5], (40, 3)) / res) + 0.5) * res
    world = MapWorld(centres, res, bounds_lo=[-2, -2, 0], bounds_hi=[2, 2, 2], clearance=pad, close=0, floor_z=-1.0)
    lo, hi = centres - res / 2, centres + res / 2
    q = rng.uniform([-1.5, -1.5, 0.0], [1.5, 1.5, 2.0], (600, 3))
    dist = np.linalg.norm(np.maximum(0, np.maximum(lo[None] - q[:, None], q[:, None] - hi[None])), axis=2).min(axis=1)
    clear = np.abs(dist - (AERIAL_RADIUS + pad)) > 1e-3
    assert np.array_equal(world.free_many("aerial", q)[clear], (dist > AERIAL_RADIUS + pad)[clear])
    assert (~world.free_many("aerial", q)).sum() > 50 and world.free_many("aerial", q).sum() > 50  # both kinds
    xy = q[:, :2]
    d2 = np.linalg.norm(np.maximum(0, np.maximum(lo[None, :, :2] - xy[:, None], xy[:, None] - hi[None, :, :2])),
                        axis=2)
    meets_z = (lo[:, 2] < GROUND_HEIGHT + pad) & (hi[:, 2] > -pad)
    d_ground = np.where(meets_z[None], d2, np.inf).min(axis=1)
    clear = np.abs(d_ground - (GROUND_RADIUS + pad)) > 1e-3
    assert np.array_equal(world.free_many("ground", xy)[clear], (d_ground > GROUND_RADIUS + pad)[clear])
    # an edge is checked along its length: from one free side of a voxel to the other through it is not free
    c = centres[0]
    a, b = c + [-1.0, 0, 0], c + [1.0, 0, 0]
    if world.free("aerial", a) and world.free("aerial", b):
        assert not world.edge_free("aerial", a, b)
