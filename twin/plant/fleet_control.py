"""The fleet's controller in the twin's diagram (issue 16): each robot's joints track a trajectory on the plant.

The robots are bodies of the MultibodyPlant with the joints of `plant/diagram.py`: a PlanarJoint (x, y, yaw) for
a ground base, prismatic x, y, z and a revolute yaw for an aerial robot (attitude-free: a point that thrusts
in any direction and turns about z). `FleetController` closes the loop on the plant's state with computed
torque, per robot and joint:

    v̇_cmd = clip(q̈_d + K_p (q_d - q) + K_d (q̇_d - q̇), ±a_max)      (none further along v once |v| >= v_max)
    τ     = M(q) v̇_cmd + C(q, q̇) q̇ - τ_g(q)                         (`CalcInverseDynamics`, gravity added back)

so a robot lags, overshoots and cuts corners as a base whose velocity loop settles in about a second would,
and never beyond its speed and acceleration limits. The references are `motion.trajectory.Trajectory`s that the
mission changes as it replans (`set_reference`); a robot without one holds where it was told to stand.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import BasicVector, LeafSystem

# Natural frequency of every joint's loop, critically damped: an error decays as (1 + ωt) e^(-ωt), to 1 % in
# 1.7 s, the settling of a mobile base's velocity controller
OMEGA = 4.0  # rad/s
KP, KD = OMEGA**2, 2.0 * OMEGA


def computed_acceleration(q_d, v_d, a_d, q, v, a_max: np.ndarray) -> np.ndarray:
    """v̇_cmd = clip(q̈_d + K_p (q_d - q) + K_d (q̇_d - q̇), ±a_max), per coordinate."""
    a = np.asarray(a_d, float) + KP * (np.asarray(q_d, float) - q) + KD * (np.asarray(v_d, float) - v)
    return np.clip(a, -a_max, a_max)


def speed_limited(a: np.ndarray, v: np.ndarray, v_max: float) -> np.ndarray:
    """`a` (translation) without its component along v when |v| >= v_max: the robot gets no faster."""
    speed = float(np.linalg.norm(v))
    if speed < v_max:
        return a
    u = v / speed
    return a - max(0.0, float(a @ u)) * u


class RobotJoints:
    """Where one robot's coordinates sit in the plant's q and v (its q = (x, y[, z], yaw) in that order)."""

    def __init__(self, plant, name: str, kind: str):
        if kind == "ground":
            j = plant.GetJointByName(f"{name}_planar")
            self.q = np.arange(j.position_start(), j.position_start() + 3)
            self.v = np.arange(j.velocity_start(), j.velocity_start() + 3)
        else:
            joints = [plant.GetJointByName(f"{name}_{a}") for a in ("x", "y", "z", "yaw")]
            self.q = np.array([j.position_start() for j in joints])
            self.v = np.array([j.velocity_start() for j in joints])
        self.name, self.kind = name, kind


class FleetController(LeafSystem):
    """Plant state in, generalized forces out: every robot tracks its reference (module docstring).

    `limits[name] = (v_max, a_max, yaw_rate_max, yaw_acc_max)` in m/s, m/s², rad/s, rad/s²."""

    def __init__(self, plant, robots: list[tuple[str, str]], limits: dict):
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._joints = [RobotJoints(plant, name, kind) for name, kind in robots]
        self._limits = limits
        self._references: dict = {}
        nq, nv = plant.num_positions(), plant.num_velocities()
        self._nq = nq
        self.DeclareVectorInputPort("plant_state", BasicVector(nq + nv))
        self.DeclareVectorOutputPort("generalized_force", BasicVector(nv), self._calc_force)

    def set_reference(self, name: str, trajectory) -> None:
        """The trajectory robot `name` follows from now on (a held Trajectory to stand still)."""
        self._references[name] = trajectory

    def reference(self, name: str):
        return self._references.get(name)

    def limits(self, name: str) -> tuple:
        return self._limits[name]

    def _calc_force(self, context, output) -> None:
        x = self.get_input_port(0).Eval(context)
        q, v = x[:self._nq], x[self._nq:]
        t = context.get_time()
        vdot = np.zeros(len(v))
        for joints in self._joints:
            traj = self._references.get(joints.name)
            qi, vi = q[joints.q], v[joints.v]
            if traj is None:  # nothing asked yet: hold still where it is
                q_d, v_d, a_d = qi, np.zeros(len(vi)), np.zeros(len(vi))
            else:
                q_d, v_d, a_d = traj.value(t), traj.derivative(t, 1), traj.derivative(t, 2)
            v_max, a_max, w_max, alpha_max = self._limits[joints.name]
            caps = np.append(np.full(len(vi) - 1, a_max), alpha_max)
            a = computed_acceleration(q_d, v_d, a_d, qi, vi, caps)
            a[:-1] *= min(1.0, a_max / max(float(np.linalg.norm(a[:-1])), 1e-12))  # |a| <= a_max, not per axis
            a[:-1] = speed_limited(a[:-1], vi[:-1], v_max)
            if abs(vi[-1]) >= w_max and a[-1] * vi[-1] > 0:
                a[-1] = 0.0
            vdot[joints.v] = a
        pc = self._plant_context
        self._plant.SetPositionsAndVelocities(pc, x)
        tau = self._plant.CalcInverseDynamics(pc, vdot, MultibodyForces(self._plant)) \
            - self._plant.CalcGravityGeneralizedForces(pc)
        output.SetFromVector(tau)


def tracking_limits(mission_spec, kinds: dict[str, str]) -> dict:
    """Each robot's (v_max, a_max, yaw_rate_max, yaw_acc_max) from the scenario's `mission` section: the limits
    its planned trajectories keep (the yaw's acceleration as `trapezoid_trajectory`'s default)."""
    w = math.radians(mission_spec.yaw_rate_deg)
    return {name: (mission_spec.ground_speed if kind == "ground" else mission_spec.aerial_speed,
                   mission_spec.acceleration, w, 4.0 * w) for name, kind in kinds.items()}
