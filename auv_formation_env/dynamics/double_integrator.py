"""Double integrator per axis: the paper's Eq. 15, the model under which its theory is exact.

State ``(x, y, z, vx, vy, vz)`` in NED (m, m/s); command ``(ax, ay, az)`` (m/s^2); no parameters.
In the paper this is the hand-point dynamics that the feedback linearisation of Eq. 12-14 produces
from the kinematic model, so (x, y) here play the role of the hand point (x_f, y_f).
"""

from __future__ import annotations

import numpy as np

from .integrate import POSITION_BOUND, SPEED_BOUND
from .layout import Layout

STATE = Layout(
    fields=("x", "y", "z", "vx", "vy", "vz"),
    groups={"position": ("x", "y", "z"), "velocity": ("vx", "vy", "vz")},
    units={"x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s"},
)
_POS, _VEL = STATE.slice("position"), STATE.slice("velocity")
#: Physical bounds on |state| for the integrator's guard (see :mod:`.integrate`).
BOUNDS = np.array([POSITION_BOUND] * 3 + [SPEED_BOUND] * 3)


def derivative(state: np.ndarray, command: np.ndarray, params: object = None) -> np.ndarray:
    """d/dt (p, v) = (v, a): shapes ``(..., 6)`` and ``(..., 3)``."""
    velocity = state[..., _VEL]
    return np.concatenate((velocity, np.broadcast_to(command, velocity.shape)), axis=-1)


def exact_step(state: np.ndarray, command: np.ndarray, dt: float) -> np.ndarray:
    """Closed-form solution under a constant command, for tests and cheap rollouts."""
    p, v = state[..., _POS], state[..., _VEL]
    return np.concatenate((p + v * dt + 0.5 * command * dt * dt, v + command * dt), axis=-1)
