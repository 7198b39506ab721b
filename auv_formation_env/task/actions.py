"""The action scaling, forward and inverse, in one place.

An agent acts in [-1, 1]^3. The forward maps turn an action into what the vehicle model takes at
the scenario's action level; the inverse maps (``*_action``) turn a command back into the action
that produces it, which is how an acceleration-level law drives the other levels
(``auv_formation_env.baselines.composed``). Both directions live here so they cannot drift
apart; the round trips are tested in ``tests/task/test_actions.py``.

- ``acceleration``: ``a = action * max_acceleration`` (m/s^2, NED axes). The 6-DoF vehicle
  realises it through its autopilots, tracking the velocity ``v + a * LEAD_TIME``
  (:func:`acceleration_setpoint`).
- ``velocity``, vehicles with a heading: surge speed ``(action_0 + 1) / 2 * max_speed`` (m/s), yaw
  rate ``action_1 * max_yaw_rate`` (rad/s), heave rate ``action_2 * max_heave_rate`` (m/s, down)
  (:func:`velocity_setpoint`). Point models (no heading) take ``action * max_speed`` as an NED
  velocity set-point, tracked with the time constant ``VELOCITY_TIME_CONSTANT``
  (:func:`point_command`).
- ``actuator`` (6-DoF only): rudder ``action_0 * rudder_max`` (rad), stern plane
  ``action_1 * stern_max`` (rad), shaft speed ``(action_2 + 1) / 2 * rpm_max`` (rpm)
  (:func:`actuator_command`).
"""

from __future__ import annotations

import numpy as np

from ..dynamics.autopilot import SETPOINT, AutopilotGains, heading_to_yaw_rate
from ..dynamics.fossen6dof import COMMAND as ACTUATORS

#: 6-DoF acceleration level: the autopilots track v + a * LEAD_TIME (s).
LEAD_TIME = 1.0
#: Point models at the velocity level: time constant of the velocity tracking (s).
VELOCITY_TIME_CONSTANT = 1.0
# Command entries, resolved once (the fleets call these every step).
_SURGE, _YAW, _HEAVE = (SETPOINT.index(f) for f in SETPOINT.fields)
_RUDDER, _STERN, _RPM = (ACTUATORS.index(f) for f in ("rudder", "stern", "rpm"))


def point_command(actions: np.ndarray, velocity: np.ndarray, level: str, max_acceleration: float,
                  max_speed: float) -> np.ndarray:
    """The acceleration of a point model (double integrator, Eq. 29) at either level: scaled
    directly, or tracking the velocity set-point ``action * max_speed``."""
    if level == "acceleration":
        return actions * max_acceleration
    return (actions * max_speed - velocity) / VELOCITY_TIME_CONSTANT


def point_velocity_action(velocity: np.ndarray, acceleration: np.ndarray,
                          max_speed: float) -> np.ndarray:
    """The velocity-level action of a point model whose tracking yields exactly ``acceleration``:
    the set-point ``v + a * VELOCITY_TIME_CONSTANT``, scaled by ``max_speed``."""
    return (velocity + acceleration * VELOCITY_TIME_CONSTANT) / max_speed


def velocity_setpoint(actions: np.ndarray, max_speed: float, max_yaw_rate: float,
                      max_heave_rate: float) -> np.ndarray:
    """The velocity level's set-points (``autopilot.SETPOINT``: surge speed m/s, yaw rate rad/s,
    heave rate m/s down), from actions in [-1, 1]."""
    out = SETPOINT.zeros(actions.shape[:-1])
    out[..., _SURGE] = (actions[..., 0] + 1) / 2 * max_speed
    out[..., _YAW] = actions[..., 1] * max_yaw_rate
    out[..., _HEAVE] = actions[..., 2] * max_heave_rate
    return out


def velocity_action(setpoint: np.ndarray, max_speed: float, max_yaw_rate: float,
                    max_heave_rate: float) -> np.ndarray:
    """Inverse of :func:`velocity_setpoint`."""
    return np.stack((2 * setpoint[..., _SURGE] / max_speed - 1,
                     setpoint[..., _YAW] / max_yaw_rate,
                     setpoint[..., _HEAVE] / max_heave_rate), axis=-1)


def actuator_command(actions: np.ndarray, rudder_max, stern_max, rpm_max) -> np.ndarray:
    """The actuator level's commands (``fossen6dof.COMMAND``: rudder and stern plane rad, shaft
    rpm)."""
    out = ACTUATORS.zeros(actions.shape[:-1])
    out[..., _RUDDER] = actions[..., 0] * rudder_max
    out[..., _STERN] = actions[..., 1] * stern_max
    out[..., _RPM] = (actions[..., 2] + 1) / 2 * rpm_max
    return out


def actuator_action(command: np.ndarray, rudder_max, stern_max, rpm_max) -> np.ndarray:
    """Inverse of :func:`actuator_command`."""
    return np.stack((command[..., _RUDDER] / rudder_max,
                     command[..., _STERN] / stern_max,
                     2 * command[..., _RPM] / rpm_max - 1), axis=-1)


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
