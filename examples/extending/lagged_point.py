"""A vehicle model, added as a user adds one: a point whose velocity follows its command with
a first-order lag.

The model is a :class:`~auv_formation_env.core.fleet.Fleet` and one ``register_fleet`` line. It has
no compiled form, so on the numba backend its numpy form runs (and the library says so once,
``auv_formation_env.backend.fallbacks()``); the agreement tests run it on both backends
(``tests/kernels/test_agreement_over_registries.py`` loads every file of this folder).
"""

from dataclasses import dataclass

import numpy as np

from auv_formation_env.core.fleet import Fleet, register_fleet
from auv_formation_env.dynamics import double_integrator
from auv_formation_env.dynamics.integrate import rk4_step
from auv_formation_env.dynamics.models import Parameters
from auv_formation_env.validation import positive


@dataclass(frozen=True)
class LaggedPointParameters(Parameters):
    """The ``[vehicle]`` table of the model."""

    lag: float = 0.8  # s, the velocity's time constant

    def __post_init__(self) -> None:
        super().__post_init__()
        positive("vehicle", "lag", self.lag)


def _derivative(state, command, lag):
    """d/dt (p, v) = (v, (v_cmd - v) / lag)."""
    velocity = state[..., 3:6]
    return np.concatenate((velocity, (command - velocity) / lag), axis=-1)


class LaggedPointFleet(Fleet):
    """State ``(x, y, z, vx, vy, vz)`` (m, m/s); the velocity action level only: an action is
    the NED velocity set-point over ``max_speed``, as for the other point models."""

    state_dim = 6

    def initial_state(self, positions, heading, speed):
        state = np.zeros((*positions.shape[:-1], 6))
        state[..., 0:3] = positions
        state[..., 3] = speed * np.cos(heading)
        state[..., 4] = speed * np.sin(heading)
        return state

    def step(self, state, actions, pv):
        s = self.scenario
        return rk4_step(_derivative, state, actions * s.max_speed, s.vehicle.lag, s.dt,
                        s.substeps, bound=double_integrator.BOUNDS)

    def position_velocity(self, state):
        return state


register_fleet("lagged_point", LaggedPointFleet, action_levels=("velocity",),
               parameters=LaggedPointParameters)
