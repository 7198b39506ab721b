"""Fleets: the action adapter and the vehicle dynamics of the followers, one class per model.

A fleet turns normalised actions ``(batch, followers, 3)`` in [-1, 1] into vehicle commands at the
scenario's action level, integrates its model over one control step, and reports what the rest of
the environment needs: each vehicle's broadcast position and NED velocity, and its full state.
Actions outside [-1, 1] are clipped; a NaN or infinite action is an error naming the agent, and
so is a state beyond the model's physical bounds (each model's ``BOUNDS``, ``dynamics.integrate``).

The action scaling (forward and inverse) is ``task.actions``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..backend import Forms
from ..dynamics import delayed_nonlinear, double_integrator, fossen6dof, kinematic
from ..dynamics.autopilot import INTEGRATORS, AutopilotGains, autopilot_command, steady_rpm
from ..dynamics.frames import quaternion_heading, quaternion_pitch, quaternion_to_rotation
from ..dynamics.integrate import rk4_step
from ..dynamics.layout import Layout
from ..dynamics.models import MODELS, DoubleIntegratorParameters, register_model
from ..dynamics.vehicles import get_vehicle
from ..registry import Registry
from ..task import actions as actions_
from ..task.observation import ATTITUDE, POSITION_VELOCITY
from ..task.scenario import Scenario
from ..validation import InputError

_VELOCITY = POSITION_VELOCITY.slice("velocity")
_DI_VELOCITY = double_integrator.STATE.slice("velocity")
_COS, _SIN, _SURGE, _YAW_RATE = (ATTITUDE.index(f) for f in (
    "cos_heading", "sin_heading", "surge", "yaw_rate"))
#: A 6-DoF fleet's state: the vehicle's, then its autopilot's integrators.
FOSSEN_FLEET_STATE = Layout(
    fields=(*fossen6dof.STATE.fields, *(f"integral_{f}" for f in INTEGRATORS.fields)),
    groups={"vehicle": fossen6dof.STATE.fields,
            "integrators": tuple(f"integral_{f}" for f in INTEGRATORS.fields)},
)


def point_attitude(velocity: np.ndarray) -> np.ndarray:
    """:meth:`Fleet.attitude` of a point: course and horizontal speed, zero pitch and rates."""
    north, east = velocity[..., 0], velocity[..., 1]
    speed = np.hypot(north, east)
    moving = speed > 1e-9
    safe = np.where(moving, speed, 1.0)
    out = ATTITUDE.zeros(velocity.shape[:-1])
    out[..., _COS] = np.where(moving, north / safe, 1.0)
    out[..., _SIN] = np.where(moving, east / safe, 0.0)
    out[..., _SURGE] = speed
    return out


def point_command(actions: np.ndarray, velocity: np.ndarray, scenario: Scenario) -> np.ndarray:
    """:func:`task.actions.point_command` with the scenario's level and limits."""
    return actions_.point_command(actions, velocity, scenario.action_level,
                                  scenario.max_acceleration, scenario.max_speed)


def velocity_setpoint(actions: np.ndarray, scenario: Scenario) -> np.ndarray:
    """:func:`task.actions.velocity_setpoint` with the scenario's limits."""
    return actions_.velocity_setpoint(actions, scenario.max_speed,
                                      np.radians(scenario.max_yaw_rate_deg),
                                      scenario.max_heave_rate)


def check_actions(actions: np.ndarray, agent_names: list[str] | None = None) -> np.ndarray:
    """Raise ``InputError`` naming the agent with a NaN or infinite action; clip to [-1, 1]."""
    actions = np.asarray(actions, dtype=float)
    finite = np.isfinite(actions).all(axis=-1)
    if not finite.all():
        raise_not_finite(actions, finite, agent_names)
    return np.clip(actions, -1.0, 1.0)


def raise_not_finite(actions: np.ndarray, finite: np.ndarray,
                     agent_names: list[str] | None) -> None:
    """The error for the first agent whose action is not finite (``finite`` per agent)."""
    world, agent = (int(v) for v in np.argwhere(~finite)[0][-2:])
    name = agent_names[agent] if agent_names else f"agent {agent}"
    raise InputError(f"action of {name} (world {world}): got "
                     f"{actions[..., agent, :].reshape(-1, 3)[world].tolist()}; allowed: "
                     "finite numbers (out-of-range values are clipped to [-1, 1])")


#: The action check's two forms (the compiled one: one pass over the batch).
CHECK_ACTIONS = Forms(check_actions, "auv_formation_env.core.compiled_fleet:check_actions")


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
        return point_attitude(pv[..., _VELOCITY])


class DoubleIntegratorFleet(Fleet):
    state_dim = double_integrator.STATE.size

    def initial_state(self, positions, heading, speed):
        s = double_integrator.STATE
        state = s.zeros(positions.shape[:-1])
        state[..., s.slice("position")] = positions
        state[..., s.index("vx")] = speed * np.cos(heading)
        state[..., s.index("vy")] = speed * np.sin(heading)
        return state

    def step(self, state, actions, pv):
        s = self.scenario
        accel = point_command(actions, state[..., _DI_VELOCITY], s)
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
        out = ATTITUDE.zeros(psi.shape)
        out[..., _COS] = np.cos(psi)
        out[..., _SIN] = np.sin(psi)
        out[..., _SURGE] = state[..., s.index("v")]
        out[..., _YAW_RATE] = state[..., s.index("r")]
        return out


class Fossen6DofFleet(Fleet):
    """6-DoF vehicles; the autopilot integrators are part of the fleet's state (after the 16
    vehicle entries), so a whole world is one array."""

    state_dim = FOSSEN_FLEET_STATE.size

    def __init__(self, scenario, batch):
        super().__init__(scenario, batch)
        names = [scenario.vehicle.vehicles[k % len(scenario.vehicle.vehicles)]
                 for k in range(self.n)]
        self.params = fossen6dof.Fossen6DofParams.from_specs([get_vehicle(v) for v in names])
        self.gains = AutopilotGains()
        self._vehicle = FOSSEN_FLEET_STATE.slice("vehicle")
        self._integrators = FOSSEN_FLEET_STATE.slice("integrators")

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
            command = actions_.actuator_command(actions, p.rudder_max, p.stern_max, p.rpm_max)
        else:
            setpoint = self._setpoint(vehicle, actions, pv[..., _VELOCITY])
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
        return actions_.acceleration_setpoint(velocity, heading, actions * s.max_acceleration,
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
            self.per_vehicle("linear_damping"), np.full(self.n, s.vehicle.nonlinear_gain),
            np.full(self.n, s.vehicle.delayed_nonlinear_gain), self.per_vehicle("state_delay"),
            s.dt / s.substeps)
        self.state_dim = delayed_nonlinear.state_size(self.params)

    def initial_state(self, positions, heading, speed):
        velocity = np.array([speed * np.cos(heading), speed * np.sin(heading), 0.0])
        return delayed_nonlinear.initial_state(
            positions, np.broadcast_to(velocity, positions.shape), self.params)

    def step(self, state, actions, pv):
        s = self.scenario
        command = point_command(actions, state[..., _VELOCITY], s)
        return delayed_nonlinear.step(state, command, self.params, s.substeps)

    def position_velocity(self, state):
        return state[..., :POSITION_VELOCITY.size]  # the state starts with p and v


#: Fleet classes by vehicle model name (``Scenario.model``, registered in ``dynamics.models``).
FLEETS: Registry[type] = Registry("scenario.model", Fleet)


def register_fleet(name: str, cls: type, action_levels=("acceleration", "velocity"),
                   parameters: type | None = None, steered: bool = False,
                   compiled: type | str | None = None) -> type:
    """Register a vehicle model: its name, the action levels it takes, its parameter section
    (``[vehicle]``; None: none), whether it steers by heading (composed baselines then map a
    point law onto its heading, speed and depth), its fleet and, optionally, the fleet's
    compiled twin (a class or a ``"module:Class"`` path; without one the fleet runs as it is on
    the numba backend)."""
    if name not in MODELS:
        register_model(name, action_levels, parameters or DoubleIntegratorParameters,
                       steered=steered)
    return FLEETS.register(name, cls, compiled=compiled)


_COMPILED = "auv_formation_env.core.compiled_fleet:"
register_fleet("double_integrator", DoubleIntegratorFleet,
               compiled=_COMPILED + "CompiledDoubleIntegratorFleet")
register_fleet("delayed_nonlinear", DelayedNonlinearFleet,
               compiled=_COMPILED + "CompiledDelayedNonlinearFleet")
register_fleet("kinematic", KinematicFleet, compiled=_COMPILED + "CompiledKinematicFleet")
register_fleet("fossen6dof", Fossen6DofFleet, compiled=_COMPILED + "CompiledFossen6DofFleet")


def make_fleet(scenario: Scenario, batch: int, backend: str = "numpy") -> Fleet:
    """The scenario's fleet in the form ``backend`` runs (:meth:`Registry.resolve`)."""
    return FLEETS.resolve(scenario.model, backend)(scenario, batch)
