"""The simulated fleet (motion/tracking.py, plant/fleet_control.py): computed-torque tracking on the twin's plant, within the limits."""
from pathlib import Path

import numpy as np
import pytest

from twin.motion.tracking import SimulatedFleet
from twin.motion.trajectory import trapezoid_trajectory
from twin.plant.diagram import build_twin
from twin.plant.fleet_control import KD, KP, RobotJoints, computed_acceleration, speed_limited
from twin.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_the_command_is_the_feedforward_on_the_plan_and_pd_off_it_clipped_at_the_limit():
    a_max = np.array([0.5, 0.5, 2.0])
    on = computed_acceleration([1, 2, 0.3], [0.1, 0, 0], [0.2, -0.1, 0], np.array([1, 2, 0.3]), np.array([0.1, 0, 0]), a_max)
    np.testing.assert_allclose(on, [0.2, -0.1, 0])
    off = computed_acceleration([0, 0, 0], [0, 0, 0], [0, 0, 0], np.array([0.01, 0, 0]), np.array([0, 0.01, 0]), a_max)
    np.testing.assert_allclose(off, [-KP * 0.01, -KD * 0.01, 0])
    far = computed_acceleration([0, 0, 0], [0, 0, 0], [0, 0, 0], np.array([5.0, -5.0, 1.0]), np.zeros(3), a_max)
    np.testing.assert_allclose(far, [-0.5, 0.5, -2.0])


def test_at_top_speed_a_robot_may_turn_and_brake_but_not_speed_up():
    v = np.array([0.4, 0.0])
    np.testing.assert_allclose(speed_limited(np.array([0.3, 0.2]), v, 0.4), [0.0, 0.2])
    np.testing.assert_allclose(speed_limited(np.array([-0.3, 0.2]), v, 0.4), [-0.3, 0.2])
    np.testing.assert_allclose(speed_limited(np.array([0.3, 0.2]), v, 0.5), [0.3, 0.2])


@pytest.fixture(scope="module")
def museum_twin():
    return build_twin(load_scenario(ROOT / "scenarios/museum.yaml"))


def test_simulated_robots_track_their_plans_within_their_limits_and_settle_on_the_goal(museum_twin):
    twin = museum_twin
    ground = next(r for r in twin.robots if r.type == "ground")
    aerial = next(r for r in twin.robots if r.type == "aerial")
    fleet = SimulatedFleet(twin, {ground.name: [-3.0, -2.0, 0.0], aerial.name: [0.0, 0.0, 1.0, 0.0]})
    plan_g = trapezoid_trajectory([[-3, -2], [0, -2], [0, 0]], v_max=0.4, a_max=0.5, yaw_start=0.0, yaw_goal=1.0,
                                  yaw_rate_max=1.0)
    plan_a = trapezoid_trajectory([[0, 0, 1], [1, 1, 2]], v_max=0.5, a_max=0.5, yaw_start=0.0, yaw_goal=0.5,
                                  yaw_rate_max=1.0)
    fleet.follow(ground.name, plan_g)
    fleet.follow(aerial.name, plan_a)
    plant = twin.plant
    pc = plant.GetMyContextFromRoot(fleet.context)
    jg = RobotJoints(plant, ground.name, "ground")
    speeds, end = [], max(plan_g.end_time(), plan_a.end_time()) + 3.0
    for t in np.arange(0.1, end, 0.1):
        poses = fleet.advance(t, moving={ground.name, aerial.name})
        speeds.append(np.linalg.norm(plant.GetVelocities(pc)[jg.v][:2]))
    # the plan's own accelerations are fed forward, so the robots lag it only by what the loop corrects: mm
    err = fleet.tracking()
    assert 0 < err[ground.name]["rms_m"] <= err[ground.name]["max_m"] < 0.02
    assert 0 < err[aerial.name]["max_m"] < 0.02  # gravity compensated: the drone neither sinks nor lags
    assert max(speeds) <= 0.4 + 1e-3  # never faster than its top speed
    np.testing.assert_allclose(poses[ground.name], [0.0, 0.0, 1.0], atol=1e-3)  # settled on the goal
    np.testing.assert_allclose(poses[aerial.name], [1.0, 1.0, 2.0, 0.5], atol=1e-3)


def test_a_robot_whose_plan_is_withdrawn_brakes_to_a_stop_where_it_is(museum_twin):
    twin = museum_twin
    ground = next(r for r in twin.robots if r.type == "ground")
    fleet = SimulatedFleet(twin, {ground.name: [-3.0, -2.0, 0.0]})
    fleet.follow(ground.name, trapezoid_trajectory([[-3, -2], [3, -2]], v_max=0.4, a_max=0.5, yaw_start=0.0,
                                                   yaw_goal=0.0, yaw_rate_max=1.0))
    for t in np.arange(0.1, 4.05, 0.1):  # at cruise by now (0.8 s to reach 0.4 m/s)
        x_then = fleet.advance(t, moving={ground.name})[ground.name][0]
    xs = [fleet.advance(t)[ground.name][0] for t in np.arange(4.1, 10.0, 0.1)]  # withdrawn: it brakes
    # to rest at its braking distance, v² / 2a = 0.4² / 1 = 0.16 m on, reversing by no more than the loop's
    # overshoot as it settles (under a millimetre)
    assert xs[-1] == pytest.approx(x_then + 0.16, abs=0.005)
    assert np.diff(xs).min() > -1e-3


def test_a_drone_whose_plan_is_withdrawn_at_full_speed_brakes_along_its_path(museum_twin):
    # v / a = 1 (0.5 m/s, 0.5 m/s²): a stop point with no braking profile would coast first; along the
    # path at a_max it comes to rest v² / 2a = 0.25 m on, at the plan's height
    twin = museum_twin
    aerial = next(r for r in twin.robots if r.type == "aerial")
    fleet = SimulatedFleet(twin, {aerial.name: [-3.0, 0.0, 1.5, 0.0]})
    fleet.follow(aerial.name, trapezoid_trajectory([[-3, 0, 1.5], [3, 0, 1.5]], v_max=0.5, a_max=0.5,
                                                   yaw_start=0.0, yaw_goal=0.0, yaw_rate_max=1.0))
    for t in np.arange(0.1, 4.05, 0.1):  # cruising at 0.5 m/s from 1 s on
        q_then = fleet.advance(t, moving={aerial.name})[aerial.name]
    Q = np.array([fleet.advance(t)[aerial.name] for t in np.arange(4.1, 10.0, 0.1)])
    assert Q[-1, 0] == pytest.approx(q_then[0] + 0.25, abs=0.01)
    assert np.diff(Q[:, 0]).min() > -1e-3 and np.abs(Q[:, 1:3] - [0.0, 1.5]).max() < 1e-3

