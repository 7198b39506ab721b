"""Fleets: the action adapter and the vehicle dynamics of the followers, one class per model.

A fleet turns normalised actions ``(batch, followers, 3)`` in [-1, 1] into vehicle commands at the
scenario's action level, integrates its model over one control step, and reports what the rest of
the environment needs: each vehicle's broadcast position and NED velocity, and its full state.
Actions outside [-1, 1] are clipped; a NaN or infinite action is an error naming the agent, and
so is a state beyond the model's physical bounds (each model's ``BOUNDS``, ``dynamics.integrate``).

Action scaling (documented in the README):

- ``acceleration``: ``a = action * max_acceleration`` (m/s^2, NED axes). The double integrator
  takes it as is; the kinematic model takes it as the hand-point acceleration of Eq. 13-14
  (evaluated in every RK4 stage, its commands saturated at max_speed, 0 m/s, max_yaw_rate_deg
  and max_heave_rate unless the scenario's ``limits`` is "none"); the Eq. 29 model takes it as
  its input u_i; the 6-DoF vehicle realises it through its autopilots, tracking the velocity
  ``v + a * lead_time`` (speed, heading and heave-rate set-points).
- ``velocity``: surge speed ``(action_0 + 1) / 2 * max_speed`` (m/s), yaw rate
  ``action_1 * max_yaw_rate`` and heave rate ``action_2 * max_heave_rate``; the double integrator
  and the Eq. 29 model, which have no heading, take ``action * max_speed`` as an NED velocity
  set-point tracked with a 1 s time constant.
- ``actuator`` (6-DoF only): rudder ``action_0 * rudder_max``, stern plane
  ``action_1 * stern_max``, shaft speed ``(action_2 + 1) / 2 * rpm_max``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .dynamics import delayed_nonlinear, double_integrator, fossen6dof, kinematic
from .dynamics.autopilot import (
    AutopilotGains,
    autopilot_command,
    heading_to_yaw_rate,
    steady_rpm,
)
from .dynamics.frames import quaternion_heading, quaternion_pitch, quaternion_to_rotation
from .dynamics.integrate import rk4_step
from .dynamics.vehicles import get_vehicle
from .task.scenario import Scenario

#: 6-DoF acceleration level: the autopilots track v + a * LEAD_TIME (s).
LEAD_TIME = 1.0
#: Double integrator at the velocity level: time constant of the velocity tracking (s).
VELOCITY_TIME_CONSTANT = 1.0


def point_attitude(velocity: np.ndarray) -> np.ndarray:
    """:meth:`Fleet.attitude` of a point: course and horizontal speed, zero pitch and rates."""
    speed = np.hypot(velocity[..., 0], velocity[..., 1])
    moving = speed > 1e-9
    safe = np.where(moving, speed, 1.0)
    out = np.zeros((*velocity.shape[:-1], 6))
    out[..., 0] = np.where(moving, velocity[..., 0] / safe, 1.0)
    out[..., 1] = np.where(moving, velocity[..., 1] / safe, 0.0)
    out[..., 3] = speed
    return out


def point_command(actions: np.ndarray, velocity: np.ndarray, scenario: Scenario) -> np.ndarray:
    """The acceleration of a point model (double integrator, Eq. 29) at either action level:
    scaled directly, or tracking the velocity set-point ``action * max_speed``."""
    if scenario.action_level == "acceleration":
        return actions * scenario.max_acceleration
    return (actions * scenario.max_speed - velocity) / VELOCITY_TIME_CONSTANT


def velocity_setpoint(actions: np.ndarray, scenario: Scenario) -> np.ndarray:
    """The velocity level's set-points ``(..., 3)``: surge speed (m/s), yaw rate (rad/s) and
    heave rate (m/s down), from actions in [-1, 1]."""
    return np.stack(((actions[..., 0] + 1) / 2 * scenario.max_speed,
                     actions[..., 1] * np.radians(scenario.max_yaw_rate_deg),
                     actions[..., 2] * scenario.max_heave_rate), axis=-1)


def acceleration_setpoint(velocity: np.ndarray, heading: np.ndarray, acceleration: np.ndarray,
                          max_speed: float, max_heave_rate: float,
                          gains: AutopilotGains) -> np.ndarray:
    """The 6-DoF acceleration level's map to autopilot set-points ``(..., 3)`` (surge speed,
    yaw rate, heave rate): track the velocity ``v + a * LEAD_TIME`` by its speed (at most
    max_speed), its course (through the heading loop) and its vertical part (at most
    max_heave_rate). Composed baselines use it too, so a law drives every level the same way."""
    target = velocity + acceleration * LEAD_TIME
    desired_heading = np.arctan2(target[..., 1], target[..., 0])
    speed = np.minimum(np.hypot(target[..., 0], target[..., 1]), max_speed)
    yaw_rate = heading_to_yaw_rate(heading, desired_heading, gains)
    heave = np.clip(target[..., 2], -max_heave_rate, max_heave_rate)
    return np.stack((speed, yaw_rate, heave), axis=-1)


def check_actions(actions: np.ndarray, agent_names: list[str] | None = None) -> np.ndarray:
    """Raise ``ValueError`` naming the agent with a NaN or infinite action; clip to [-1, 1]."""
    actions = np.asarray(actions, dtype=float)
    finite = np.isfinite(actions).all(axis=-1)
    if not finite.all():
        world, agent = (int(v) for v in np.argwhere(~finite)[0][-2:])
        name = agent_names[agent] if agent_names else f"agent {agent}"
        raise ValueError(f"action of {name} (world {world}): got "
                         f"{actions[..., agent, :].reshape(-1, 3)[world].tolist()}; allowed: "
                         "finite numbers (out-of-range values are clipped to [-1, 1])")
    return np.clip(actions, -1.0, 1.0)


class Fleet(ABC):
    """Common interface; see the module docstring."""

    state_dim: int

    def __init__(self, scenario: Scenario, batch: int):
        self.scenario = scenario
        self.batch = batch
        self.n = scenario.n_followers + int(scenario.leader == "agent")

    def per_vehicle(self, name: str) -> np.ndarray:
        """A per-follower scenario value for every vehicle; a leader agent takes follower 0's."""
        values = self.scenario.per_follower(name)
        return np.concatenate((values[:1], values)) if len(values) < self.n else values

    @abstractmethod
    def initial_state(self, positions: np.ndarray, heading: float, speed: float) -> np.ndarray:
        """States ``(worlds, vehicles, state_dim)`` at ``positions`` ``(worlds, vehicles, 3)``,
        on ``heading``, at ``speed`` (any number of worlds: episodes start per world)."""

    @abstractmethod
    def step(self, state: np.ndarray, actions: np.ndarray, pv: np.ndarray) -> np.ndarray:
        """Apply clipped actions for one control step; returns the new state array. ``pv`` is
        :meth:`position_velocity` of ``state``, which the caller already holds."""

    @abstractmethod
    def position_velocity(self, state: np.ndarray) -> np.ndarray:
        """``(batch, followers, 6)``: the point the formation is about and its NED velocity."""

    def attitude(self, state: np.ndarray, pv: np.ndarray) -> np.ndarray:
        """``(batch, followers, 6)``: cos psi, sin psi, pitch, surge speed, yaw rate, pitch rate
        (the observation's own-vehicle block). Point models, which have no heading, report the
        course and horizontal speed of their velocity and zero angles and rates."""
        return point_attitude(pv[..., 3:6])


class DoubleIntegratorFleet(Fleet):
    state_dim = double_integrator.STATE.size

    def initial_state(self, positions, heading, speed):
        state = np.zeros((*positions.shape[:-1], 6))
        state[..., 0:3] = positions
        state[..., 3] = speed * np.cos(heading)
        state[..., 4] = speed * np.sin(heading)
        return state

    def step(self, state, actions, pv):
        s = self.scenario
        accel = point_command(actions, state[..., 3:6], s)
        return rk4_step(double_integrator.derivative, state, accel, None, s.dt, s.substeps,
                        bound=double_integrator.BOUNDS)

    def position_velocity(self, state):
        return state


class KinematicFleet(Fleet):
    state_dim = kinematic.STATE.size

    def __init__(self, scenario, batch):
        super().__init__(scenario, batch)
        limits = {}
        if scenario.limits == "saturate":
            limits = {"max_speed": scenario.max_speed, "min_speed": 0.0,
                      "max_yaw_rate": np.radians(scenario.max_yaw_rate_deg),
                      "max_heave_rate": scenario.max_heave_rate}
        self.params = kinematic.KinematicParams(
            self.per_vehicle("lambda_v"), self.per_vehicle("lambda_r"),
            self.per_vehicle("lambda_z"), self.per_vehicle("hand_distance"), **limits,
        )

    def initial_state(self, positions, heading, speed):
        """Positions are hand points; the centre of gravity sits d behind them."""
        s = kinematic.STATE
        state = s.zeros(positions.shape[:-1])
        d = self.params.hand_distance
        state[..., s.index("x")] = positions[..., 0] - d * np.cos(heading)
        state[..., s.index("y")] = positions[..., 1] - d * np.sin(heading)
        state[..., s.index("z")] = positions[..., 2]
        state[..., s.index("psi")] = heading
        state[..., s.index("v")] = speed
        return state

    def step(self, state, actions, pv):
        s = self.scenario
        if s.action_level == "acceleration":
            return rk4_step(kinematic.hand_point_derivative, state, actions * s.max_acceleration,
                            self.params, s.dt, s.substeps, bound=kinematic.BOUNDS)
        return rk4_step(kinematic.derivative, state, velocity_setpoint(actions, s), self.params,
                        s.dt, s.substeps, bound=kinematic.BOUNDS)

    def position_velocity(self, state):
        return kinematic.hand_point(state, self.params)

    def attitude(self, state, pv):
        s = kinematic.STATE
        psi = state[..., s.index("psi")]
        out = np.zeros((*psi.shape, 6))
        out[..., 0], out[..., 1] = np.cos(psi), np.sin(psi)
        out[..., 3] = state[..., s.index("v")]
        out[..., 4] = state[..., s.index("r")]
        return out


class Fossen6DofFleet(Fleet):
    """6-DoF vehicles; the autopilot integrators are part of the fleet's state (after the 16
    vehicle entries), so a whole world is one array."""

    state_dim = fossen6dof.STATE.size + 3

    def __init__(self, scenario, batch):
        super().__init__(scenario, batch)
        names = [scenario.vehicles[k % len(scenario.vehicles)] for k in range(self.n)]
        self.params = fossen6dof.Fossen6DofParams.from_specs([get_vehicle(v) for v in names])
        self.gains = AutopilotGains()
        self._vehicle = slice(0, fossen6dof.STATE.size)
        self._integrators = slice(fossen6dof.STATE.size, self.state_dim)

    def initial_state(self, positions, heading, speed):
        vehicle = fossen6dof.initial_state(
            positions.shape[:-1], position=positions,
            euler=np.array([0.0, 0.0, heading]), surge=speed,
            rpm=steady_rpm(self.params, np.full(self.n, speed)),
        )
        return np.concatenate((vehicle, np.zeros((*positions.shape[:-1], 3))), axis=-1)

    def step(self, state, actions, pv):
        s = self.scenario
        vehicle = fossen6dof.component_major(state[..., self._vehicle])
        integrators = state[..., self._integrators]
        if s.action_level == "actuator":
            p = self.params
            command = np.stack((actions[..., 0] * p.rudder_max, actions[..., 1] * p.stern_max,
                                (actions[..., 2] + 1) / 2 * p.rpm_max), axis=-1)
        else:
            setpoint = self._setpoint(vehicle, actions, pv[..., 3:6])
            command, integrators = autopilot_command(setpoint, vehicle, integrators,
                                                     self.params, self.gains, s.dt)
        vehicle = rk4_step(fossen6dof.derivative, vehicle, command, self.params, s.dt,
                           s.substeps, fossen6dof.normalise, fossen6dof.BOUNDS)
        return np.concatenate((vehicle, integrators), axis=-1)

    def _setpoint(self, vehicle, actions, velocity):
        s = self.scenario
        if s.action_level == "velocity":
            return velocity_setpoint(actions, s)
        heading = quaternion_heading(vehicle[..., fossen6dof.STATE.slice("quaternion")])
        return acceleration_setpoint(velocity, heading, actions * s.max_acceleration,
                                     s.max_speed, s.max_heave_rate, self.gains)

    def attitude(self, state, pv):
        s = fossen6dof.STATE
        quaternion = state[..., s.slice("quaternion")]
        w, x, y, z = (quaternion[..., k] for k in range(4))
        r11, r21 = 1 - 2 * (y * y + z * z), 2 * (x * y + z * w)  # cos psi cos theta, sin psi ..
        norm = np.maximum(np.hypot(r11, r21), 1e-12)
        return np.stack((r11 / norm, r21 / norm, quaternion_pitch(quaternion),
                         state[..., s.index("u")], state[..., s.index("r")],
                         state[..., s.index("q")]), axis=-1)

    def position_velocity(self, state):
        vehicle = state[..., self._vehicle]
        s = fossen6dof.STATE
        rot = quaternion_to_rotation(vehicle[..., s.slice("quaternion")])
        velocity = np.einsum("...ij,...j->...i", rot, vehicle[..., s.slice("linear_velocity")])
        return np.concatenate((vehicle[..., s.slice("position")], velocity), axis=-1)


class DelayedNonlinearFleet(Fleet):
    """The paper's Eq. 29 vehicles; the velocity history of the delayed term is part of the
    state, so a world stays one array (and resets, copies and ``state()`` need nothing extra)."""

    def __init__(self, scenario, batch):
        super().__init__(scenario, batch)
        s = scenario
        self.params = delayed_nonlinear.DelayedNonlinearParams.build(
            self.per_vehicle("linear_damping"), np.full(self.n, s.nonlinear_gain),
            np.full(self.n, s.delayed_nonlinear_gain), self.per_vehicle("state_delay"),
            s.dt / s.substeps)
        self.state_dim = delayed_nonlinear.state_size(self.params)

    def initial_state(self, positions, heading, speed):
        velocity = np.array([speed * np.cos(heading), speed * np.sin(heading), 0.0])
        return delayed_nonlinear.initial_state(
            positions, np.broadcast_to(velocity, positions.shape), self.params)

    def step(self, state, actions, pv):
        s = self.scenario
        command = point_command(actions, state[..., 3:6], s)
        return delayed_nonlinear.step(state, command, self.params, s.substeps)

    def position_velocity(self, state):
        return state[..., 0:6]


FLEETS = {
    "double_integrator": DoubleIntegratorFleet,
    "delayed_nonlinear": DelayedNonlinearFleet,
    "kinematic": KinematicFleet,
    "fossen6dof": Fossen6DofFleet,
}


def make_fleet(scenario: Scenario, batch: int, backend: str = "numpy") -> Fleet:
    """The scenario's fleet; ``backend="numba"`` picks its compiled twin where one exists."""
    if backend == "numba":
        from .core.compiled_fleet import COMPILED_FLEETS

        if scenario.model in COMPILED_FLEETS:
            return COMPILED_FLEETS[scenario.model](scenario, batch)
    return FLEETS[scenario.model](scenario, batch)
