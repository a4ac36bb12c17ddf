"""The closed loop in an initially unknown environment (twin/mission/, `twin run --map unknown`)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from twin.cli import main
from twin.mission import Mission, parse_failures, self_filter, FleetRobot

ROOT = Path(__file__).resolve().parents[1]
MUSEUM = str(ROOT / "scenarios/museum.yaml")
SHORT = "{region: {samples: 300}, mission: {max_rounds: 2, cc_iterations: 10}}"


def test_parse_failures_reads_robot_at_time_and_refuses_the_rest():
    assert parse_failures(["aerial_0@30", "ground_1@2.5"]) == [("aerial_0", 30.0), ("ground_1", 2.5)]
    for bad in ("aerial_0", "@3", "aerial_0@soon"):
        with pytest.raises(ValueError, match="ROBOT@SECONDS"):
            parse_failures([bad])


def test_self_filter_drops_points_on_the_fleets_own_bodies():
    robots = [FleetRobot("g", "ground", None, None, np.array([0.0, 0.0, 0.0])),
              FleetRobot("a", "aerial", None, None, np.array([2.0, 0.0, 1.5, 0.0]))]
    p = np.array([[0.1, 0.0, 0.3],  # on the ground robot
                  [0.1, 0.0, 1.2],  # above it: kept
                  [2.0, 0.2, 1.5],  # on the aerial robot
                  [3.0, 0.0, 1.5]])  # kept
    np.testing.assert_array_equal(self_filter(p, robots), p[[1, 3]])


def test_the_loop_sends_no_robot_to_a_pose_that_contributes_nothing():
    """Mission.pick_goals, which gives the loop its goals each round: of two aerial poses, the one looking at
    the painting is a goal; the one turned away from it (eq. 11 contribution 0 < T_c) is not, and is logged."""
    from twin.pipeline3d import build_problem3d
    from twin.placement.result import PlacedSensor
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(MUSEUM, override_text="{region: {samples: 300}}"), seed=0)
    mission = Mission(problem, seed=0)
    aerial = next(t for t in problem.types if t.kind == "aerial")
    sees = PlacedSensor(aerial, np.array([0.5, 1.7, 1.5, math.radians(90)]))
    away = PlacedSensor(aerial, np.array([0.5, 1.7, 1.5, math.radians(270)]))
    goals = mission.placement.pick_goals([sees, away], problem.evaluator)
    assert len(goals) == 1 and next(iter(goals.values())) is sees and sees.contribution == 1.0
    assert away.contribution == 0.0
    assert [e["event"] for e in mission.events] == ["not-driven"] and mission.events[0]["contribution"] == 0.0


@pytest.mark.slow
def test_unknown_museum_run_maps_moves_and_covers_without_collisions(tmp_path):
    """End to end at a reduced budget: the map is good, nobody collides, the painting is largely covered, and
    every output is written (map.bt reloads as the same map)."""
    out = tmp_path / "u"
    text = "{region: {samples: 400}, mission: {max_rounds: 5}}"
    assert main(["run", MUSEUM, "--out", str(out), "--seed", "1", "--quiet", "--scenario-text", text]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["complete"] and rec["map"] == "unknown"
    assert rec["collisions"] == {"robot_environment": 0, "robot_robot": 0}
    assert rec["npde"] < 0.15, rec["rounds"]
    assert rec["map_quality"]["precision"] >= 0.9 and rec["map_quality"]["recall"] >= 0.8
    assert sum(rec["travel_m"].values()) > 1.0 and rec["sim_time_s"] > 0
    # the fleet is simulated: every robot tracked its plans, off them by at most a stop's braking distance
    # (0.5² / (2 x 0.5) = 0.25 m for a drone at full speed) and far less on average
    errors = rec["tracking_error_m"]
    assert set(errors) == set(rec["travel_m"]) and max(e["max_m"] for e in errors.values()) > 0
    assert all(0 <= e["rms_m"] <= e["max_m"] <= 0.25 + 0.02 and e["rms_m"] < 0.05 for e in errors.values())
    assert set(rec["timings_s"]) == {"optimise", "plan", "simulate", "map"}
    assert any(e[1] == "best" for e in rec["cc_events"])  # CC's own events are in the record
    for name in ("map.bt", "coverage.png", "replay.html", "scene.html"):
        assert (out / name).stat().st_size > 1000, name
    assert any((out / "views").iterdir())
    from twin.perception.octomap_map import OccupancyMap
    reloaded = OccupancyMap.read(out / "map.bt")
    assert reloaded.stats()["occupied_voxels"] == rec["map_stats"]["occupied_voxels"]


def test_the_closed_loops_last_move_is_to_the_refined_incumbent():
    """Mission.refined, the goals of the loop's last move once CC's stop rule fired: CC's incumbent after the
    refinement step (`pipeline.refined`: the swap, then the joint polish), as a known map's run ends, scored on
    the evaluator given (the map's in the loop), never worse, its robots free, and recorded as an event."""
    from twin.pipeline3d import build_problem3d
    from twin.placement.result import score_layout
    from twin.scenario import load_scenario
    text = "{region: {samples: 300}, optimiser: {patience: 5, target_npde: null}}"
    problem = build_problem3d(load_scenario(MUSEUM, override_text=text), seed=0)
    mission = Mission(problem, seed=0)
    mission.explore()  # the first depth images: a map with the painting on it
    mission.placement.optimise(30)  # Alg. 1 on that map
    evaluator = mission.placement.map_problem().evaluator
    before = score_layout(evaluator, list(mission.placement.cc.best_layout))
    goals = mission.placement.refined(evaluator)
    assert score_layout(evaluator, goals) <= before + 1e-12
    [event] = [e for e in mission.events if e["event"] == "refined"]
    assert event["npde_map_before"] == pytest.approx(before) and event["robots"] == len(goals)
    assert all(s.sensor_type.feasible(s.params) for s in goals)


@pytest.mark.slow
def test_car_door_robots_crowding_the_door_all_get_there_without_collisions(tmp_path):
    """Four ground robots in front of a 1 m door, behind cartons the Kinects cannot see beside them: every robot
    drives (none stays stuck behind another's goal), nobody touches a carton or another robot, and the door is
    mostly covered after a few rounds."""
    out = tmp_path / "cd"
    text = "{region: {samples: 500}, mission: {max_rounds: 6}}"
    assert main(["run", str(ROOT / "scenarios/car_door_room.yaml"), "--out", str(out), "--seed", "0", "--quiet",
                 "--scenario-text", text]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["collisions"] == {"robot_environment": 0, "robot_robot": 0}
    assert rec["min_robot_distance_m"] >= 0.1 - 1e-6  # the scenario's robot_margin
    assert all(d > 3.0 for d in rec["travel_m"].values()), rec["travel_m"]  # all crossed the room
    assert len(rec["sensors"]) == 4 and rec["npde"] < 0.25, rec["rounds"]


@pytest.mark.slow
@pytest.mark.parametrize("restarts", [0, 2])
def test_when_the_rounds_run_out_before_ccs_stop_rule_the_last_move_is_refined(tmp_path, restarts):
    """One round of 10 CC iterations cannot meet the museum's target: that round's move goes to the refined
    incumbent (the swap and the polish), as CC's own stop would send it, and without restarts the loop ends by
    `max_rounds`. With them (the default), a fresh Alg. 1 on that round's map, run to its own stop, meets it."""
    out = tmp_path / "one"
    text = "{region: {samples: 300}, mission: {max_rounds: 1, cc_iterations: 10}, optimiser: {restarts: %d}}" % restarts
    assert main(["run", MUSEUM, "--out", str(out), "--seed", "0", "--quiet", "--scenario-text", text]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["stop_reason"] == ("rounds" if restarts == 0 else "target") and len(rec["rounds"]) == 1
    [refined] = [e for e in rec["events"] if e["event"] == "refined"]  # once, at the last round's move
    assert rec["collisions"] == {"robot_environment": 0, "robot_robot": 0}


@pytest.mark.slow
def test_a_failed_robot_stops_and_the_run_completes_from_a_saved_map(tmp_path):
    """--map PATH.bt (pre-loaded) and --fail: the failed robot never moves after T and is not in the layout."""
    first = tmp_path / "first"
    assert main(["run", MUSEUM, "--out", str(first), "--seed", "2", "--quiet", "--scenario-text", SHORT]) == 0
    out = tmp_path / "fault"
    assert main(["run", MUSEUM, "--map", str(first / "map.bt"), "--fail", "aerial_0@0.5", "--out", str(out),
                 "--seed", "2", "--quiet", "--scenario-text", SHORT]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["complete"] and rec["failed_robots"] == ["aerial_0"]
    assert "aerial_0" not in {s["robot"] for s in rec["sensors"]}
    assert rec["travel_m"]["aerial_0"] < 0.01  # it stopped before it could go anywhere
    assert any(e["event"] == "failure" for e in rec["events"])
    assert rec["collisions"] == {"robot_environment": 0, "robot_robot": 0}


def test_ctrl_c_writes_the_run_so_far_marked_incomplete(tmp_path, monkeypatch):
    from twin.mission.placement_round import PlacementRound
    calls = {"n": 0}
    original = PlacementRound.optimise

    def interrupted(self, iterations):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self, iterations)

    monkeypatch.setattr(PlacementRound, "optimise", interrupted)
    out = tmp_path / "int"
    assert main(["run", MUSEUM, "--out", str(out), "--seed", "3", "--quiet", "--scenario-text", SHORT,
                 "--meshcat", "--meshcat-port", "0"]) == 130  # live drawing runs too
    rec = json.loads((out / "result.json").read_text())
    assert rec["complete"] is False and rec["stop_reason"] == "interrupted"
    assert len(rec["rounds"]) == 1 and (out / "map.bt").exists()


@pytest.mark.parametrize("argv, expected", [
    (["--fail", "aerial_0"], "ROBOT@SECONDS"),
    (["--fail", "nobody@3"], "no such robot"),
    (["--map", "missing.bt"], "existing OctoMap .bt"),
])
def test_bad_mission_arguments_give_one_line_and_status_2(tmp_path, capsys, argv, expected):
    out = tmp_path / "bad"
    assert main(["run", MUSEUM, "--out", str(out), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err
    assert not (out / "result.json").exists()


def test_the_guard_sees_a_standing_robot_within_braking_distance_ahead_and_no_other():
    from functools import partial
    from twin.mission.guard import bump_ahead
    from twin.motion.trajectory import trapezoid_trajectory
    from twin.plant.bodies import ROBOT_RADIUS
    ahead = partial(bump_ahead, acceleration=0.5, step_s=0.1, robot_margin=0.15)  # the guard needs only the limits
    a = FleetRobot("a", "ground", None, None, np.array([0.0, 0.0, 0.0]))
    traj = trapezoid_trajectory([[0, 0], [10, 0]], v_max=0.4, a_max=0.5, yaw_start=0.0, yaw_goal=0.0,
                                yaw_rate_max=1.0)
    t = 3.0  # cruising at 0.4 m/s, at x = 1.04: braking takes 0.8 s and 0.16 m, the look-ahead 1 s and 0.4 m
    a.q = traj.value(t)
    gap = 2 * ROBOT_RADIUS["ground"]  # centre distance of two bodies that touch

    def standing_at(x, y=0.0):
        return [FleetRobot("b", "ground", None, None, np.array([a.q[0] + gap + x, y, 0.0]))]

    assert ahead(a, traj, t, standing_at(0.3))  # 0.3 m ahead: within 0.4 m, less the guard
    assert not ahead(a, traj, t, standing_at(0.6))  # beyond what it covers before it could stop
    assert not ahead(a, traj, t, standing_at(0.3, y=1.0))  # beside the path
    assert not ahead(a, trapezoid_trajectory([[1.04, 0]], v_max=0.4, a_max=0.5, yaw_start=0.0, yaw_goal=0.0,
                                             yaw_rate_max=1.0), 0.0, standing_at(0.3))


def test_a_ground_robot_is_blocked_by_mapped_voxels_at_its_height_only():
    # the body is a cylinder from the floor tolerance to its top (BODIES): the floor's voxel layer and voxels
    # above the body never block it, one beside the path at any height in between does, exactly in the plane
    from types import SimpleNamespace
    from twin.mission.guard import blocked_ahead, obstacle_points
    from twin.motion.trajectory import trapezoid_trajectory
    from twin.plant.bodies import BODIES
    res, body = 0.1, BODIES["ground"]
    a = FleetRobot("a", "ground", SimpleNamespace(clearance=0.1), None, np.zeros(3))
    traj = trapezoid_trajectory([[0, 0], [4, 0]], v_max=0.4, a_max=0.5, yaw_start=0.0, yaw_goal=0.0,
                                yaw_rate_max=1.0)
    need = body.radius + 0.05 + 0.5 * res  # body, half the clearance, half a voxel

    def blocked(x, y, z):
        return blocked_ahead(a, traj, 0.0, obstacle_points(np.array([[x, y, z]]), res)["ground"], res)

    assert not blocked(2.0, 0.0, 0.5 * res)  # the floor's layer
    assert not blocked(2.0, 0.0, body.height + 0.5 * res + 0.01)  # a cell wholly above the body
    for z in (1.5 * res, 0.5 * body.height, body.height):
        assert blocked(2.0, need - 0.01, z) and not blocked(2.0, need + 0.01, z)  # at knee, waist and top height
    assert not blocked(-1.0, 0.0, 0.25)  # behind where it starts: t runs forward only
    assert not blocked_ahead(a, traj, 0.0, obstacle_points(np.zeros((0, 3)), res)["ground"], res)  # no map yet
    assert not blocked(4.0 + need + 0.01, 0.0, 0.25) and blocked(4.0 + need - 0.01, 0.0, 0.25)  # the path's box


def test_a_cycle_of_goals_is_found_and_no_chain_is_taken_for_one():
    from twin.mission.planning import goal_cycle
    at = {"a": "b", "b": "c", "c": "a", "d": "a"}  # a's goal is where b stands, ...; d waits on a: no cycle
    cycle = goal_cycle({n: None for n in at}, lambda x, y: at[x] == y)
    assert sorted(cycle) == ["a", "b", "c"]
    chain = {"a": "b", "b": "c", "c": None}
    assert goal_cycle({n: None for n in chain}, lambda x, y: chain[x] == y) == []


def test_three_ground_robots_that_trade_places_in_a_ring_all_get_there():
    # each goes where the next one stands: no start delay can order that; one waits aside, the others move
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(MUSEUM, override_text="{region: {samples: 200}}"), seed=0)
    mission = Mission(problem, seed=0)
    mission.capture()  # the room as the robots see it from their starts
    g = [r for r in mission.robots if r.kind == "ground"][:3]
    goals = {g[0].name: g[1].q.copy(), g[1].name: g[2].q.copy(), g[2].name: g[0].q.copy()}
    assert mission.motion.move(goals) == []
    for name, goal in goals.items():
        np.testing.assert_allclose(mission.motion.by_name[name].q[:2], goal[:2], atol=0.01)
    assert any(e["event"] == "goal-cycle" for e in mission.events)
    assert mission.world.collisions == {"robot_environment": 0, "robot_robot": 0}


def test_a_robot_standing_at_its_home_where_a_goal_is_waits_aside_and_the_goal_is_reached():
    # starts near the virtual camera are where layouts want robots: going "home" would leave it in the way
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(MUSEUM, override_text="{region: {samples: 200}}"), seed=0)
    mission = Mission(problem, seed=0)
    mission.capture()
    g0, g1 = [r for r in mission.robots if r.kind == "ground"][:2]
    goals = {g1.name: g0.q.copy()}  # g1 must go where g0 stands, at g0's home
    aside = mission._out_of_the_way(goals)
    assert set(aside) == {g0.name} and not np.allclose(aside[g0.name], g0.q)
    rule = mission._apart_rule.kinds_apart
    assert rule(g0.kind, aside[g0.name], g1.kind, goals[g1.name])  # apart from the goal it was in the way of
    assert all(rule(g0.kind, aside[g0.name], o.kind, o.q) for o in mission.robots if o is not g0 and o is not g1)
    assert mission.motion.move({**goals, **aside}) == []
    np.testing.assert_allclose(g1.q[:2], goals[g1.name][:2], atol=0.01)
    assert mission.world.collisions == {"robot_environment": 0, "robot_robot": 0}


def test_a_robot_that_still_stands_at_its_layout_pose_keeps_it_when_a_new_goal_fails():
    # the new layout gave its samples to a pose whose robot never got there: the old one still stands and sees
    from twin.pipeline3d import build_problem3d
    from twin.placement.result import PlacedSensor
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(MUSEUM, override_text="{region: {samples: 100}}"), seed=0)
    mission = Mission(problem, seed=0)
    a, b, c = mission.robots[0], mission.robots[1], mission.robots[2]
    pose = lambda r: PlacedSensor(mission._type_of(r), r.q.copy())
    mission.layout = {a.name: pose(a), c.name: pose(c)}
    c.q = c.q + np.array([0.5, 0.0, 0.0])  # c left its pose (sent aside): it holds none now
    a.q = a.q + 0.004  # a settled 4 mm off it (a drone's tracking error): it still holds it
    a.q[-1] += 2 * np.pi  # and its simulated yaw joint wound on a full turn past the optimiser's [0, 2π)
    goals = {b.name: pose(b)}
    assert set(mission._layout_after_move(goals, unreachable=[b.name])) == {a.name}
    assert set(mission._layout_after_move(goals, unreachable=[])) == {a.name, b.name}
    a.alive = False
    assert set(mission._layout_after_move(goals, unreachable=[])) == {b.name}


def test_two_pairs_of_ground_robots_that_swap_places_all_get_there():
    # two cycles of goals at once (the car door's crowded front asked for this): each needs one robot aside;
    # with one cycle broken, the other pair stays put, since alone neither robot of a pair can move
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(MUSEUM, override_text="{region: {samples: 200}}"), seed=0)
    mission = Mission(problem, seed=0)
    mission.capture()
    g = [r for r in mission.robots if r.kind == "ground"][:4]
    goals = {g[0].name: g[1].q.copy(), g[1].name: g[0].q.copy(), g[2].name: g[3].q.copy(), g[3].name: g[2].q.copy()}
    assert mission.motion.move(goals) == []
    for name, goal in goals.items():
        np.testing.assert_allclose(mission.motion.by_name[name].q[:2], goal[:2], atol=0.01)
    cycles = [e for e in mission.events if e["event"] == "goal-cycle"]
    assert len(cycles) == 2 and {frozenset(e["robots"]) for e in cycles} == \
        {frozenset(r.name for r in g[:2]), frozenset(r.name for r in g[2:])}
    assert mission.world.collisions == {"robot_environment": 0, "robot_robot": 0}
