"""Acceleration-level laws composed with the environment's own mappings, for the other levels.

Every baseline is a law at the acceleration level. For a scenario at the ``velocity`` or
``actuator`` level, :class:`ComposedPolicy` turns the law's acceleration into that level's action
with the same functions the environment applies at its acceleration level, fed from the
observation only:

- point models (double integrator, Eq. 29) at the velocity level: the velocity set-point
  ``v + a * VELOCITY_TIME_CONSTANT`` (``task.actions``), which the environment's velocity
  tracking turns back into exactly ``a``;
- vehicles with a heading (Eq. 11, 6-DoF) at the velocity level: ``acceleration_setpoint``, the
  6-DoF acceleration level's map (speed, heading loop, heave rate), with the heading, speed and
  rates from the observation's own-vehicle block;
- 6-DoF at the actuator level: those set-points through the environment's autopilot
  (``autopilot_from_measurements``), whose integrators the policy keeps in its ``state``.

The vehicles' parameter sets (limits and feed-forward of the autopilot) are model knowledge, given
at construction like the action scaling; rows of a batch are the agents in order, repeated per
world, as the environment and the VecEnv lay them out.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from auv_formation_env.dynamics.autopilot import AutopilotGains, autopilot_from_measurements
from auv_formation_env.dynamics.fossen6dof import Fossen6DofParams
from auv_formation_env.dynamics.models import MODELS
from auv_formation_env.dynamics.vehicles import get_vehicle
from auv_formation_env.task.actions import (
    acceleration_setpoint,
    actuator_action,
    point_velocity_action,
    velocity_action,
)
from auv_formation_env.validation import InputError

from .policy import Policy, restart_rows


class ComposedPolicy(Policy):
    """``law`` (an acceleration-level baseline) at ``level``; see the module docstring."""

    def __init__(self, law: Policy, level: str, model: str, max_speed: float,
                 max_yaw_rate_deg: float, max_heave_rate: float, dt: float,
                 vehicles: tuple[str, ...] = ("remus100",), n_agents: int = 1,
                 gains: AutopilotGains | None = None):
        super().__init__(law.layout.slots, law.max_acceleration)
        if level not in ("velocity", "actuator"):
            raise InputError(f"level: got {level!r}; allowed: velocity, actuator")
        if level == "actuator" and model != "fossen6dof":
            raise InputError(f"level: got 'actuator' with model {model!r}; allowed: actuator "
                             "only with fossen6dof")
        self.law, self.level, self.model = law, level, model
        self.name = f"{law.name}@{level}"
        self.max_speed, self.max_heave_rate = max_speed, max_heave_rate
        self.max_yaw_rate = np.radians(max_yaw_rate_deg)
        self.dt, self.vehicles, self.n_agents = dt, tuple(vehicles), n_agents
        self.gains = gains or AutopilotGains()
        self._params: dict[int, Fossen6DofParams] = {}

    @classmethod
    def for_scenario(cls, law: Policy, scenario) -> ComposedPolicy:
        return cls(law, scenario.action_level, scenario.model, scenario.max_speed,
                   scenario.max_yaw_rate_deg, scenario.max_heave_rate, scenario.dt,
                   getattr(scenario.vehicle, "vehicles", ("remus100",)),
                   scenario.n_followers + int(scenario.leader == "agent"))

    def params(self, rows: int) -> Fossen6DofParams:
        """The vehicles' parameters for ``rows`` observations (agents repeated per world)."""
        if rows not in self._params:
            if rows % self.n_agents:
                raise InputError(f"observation: got {rows} rows; allowed: a multiple of the "
                                 f"{self.n_agents} agents, in agent order")
            names = [self.vehicles[(j % self.n_agents) % len(self.vehicles)]
                     for j in range(rows)]
            self._params[rows] = Fossen6DofParams.from_specs([get_vehicle(v) for v in names])
        return self._params[rows]

    def act_with_state(self, fields, state, episode_start):
        law_state, integrators = (None, None) if state is None else state
        law_action, law_state = self.law.act_with_state(fields, law_state, episode_start)
        acceleration = np.clip(law_action, -1.0, 1.0) * self.max_acceleration
        velocity = fields["own_velocity"]
        if not MODELS.get(self.model).steered:  # a point: its acceleration directly
            return point_velocity_action(velocity, acceleration, self.max_speed), (
                law_state, integrators)
        heading = np.arctan2(fields["own_heading"][:, 1], fields["own_heading"][:, 0])
        setpoint = acceleration_setpoint(velocity, heading, acceleration, self.max_speed,
                                         self.max_heave_rate, self.gains)
        if self.level == "velocity":
            action = velocity_action(setpoint, self.max_speed, self.max_yaw_rate,
                                     self.max_heave_rate)
            return action, (law_state, integrators)
        return self._actuate(fields, setpoint, law_state, integrators, episode_start)

    def _actuate(self, fields, setpoint, law_state, integrators, episode_start):
        rows = len(setpoint)
        if integrators is None:
            integrators = np.zeros((rows, 3))
        integrators = np.where(restart_rows(episode_start, rows)[:, None], 0.0, integrators)
        p = self.params(rows)
        command, integrators = autopilot_from_measurements(
            setpoint, fields["own_surge"], fields["own_pitch"], fields["own_pitch_rate"],
            fields["own_yaw_rate"], fields["own_velocity"][:, 2], integrators, p, self.gains,
            self.dt)
        action = actuator_action(command, p.rudder_max, p.stern_max, p.rpm_max)
        return action, (law_state, integrators)

    def act(self, fields):
        return self.act_with_state(fields, None, None)[0]


def compose(law: Policy, scenario: Any) -> Policy:
    """``law`` as is at the acceleration level, else composed for the scenario's level."""
    if scenario.action_level == "acceleration":
        return law
    return ComposedPolicy.for_scenario(law, scenario)
