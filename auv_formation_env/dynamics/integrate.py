"""The one integrator: classical fourth-order Runge-Kutta over fixed sub-steps.

Every vehicle model is a pure ``derivative(state, command, params) -> state_dot`` over arrays shaped
``(batch, agents, state_dim)``; the command is held constant over the step (zero-order hold). The
integrator builds new arrays and never writes into ``state``, ``command`` or ``params``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..validation import InputError

Derivative = Callable[[np.ndarray, Any, Any], np.ndarray]
Projection = Callable[[np.ndarray], np.ndarray]

#: Physical bounds of the guard (:func:`check_finite`): no state beyond them is a vehicle.
#: Positions: 2.0e7 m, half the Earth's circumference (m).
POSITION_BOUND = 2.0e7
#: Linear velocities: 1,500 m/s, the speed of sound in sea water; no vehicle nears it (m/s).
SPEED_BOUND = 1500.0
#: Angular rates: 100 rad/s, 16 turns a second, beyond any hull (rad/s).
RATE_BOUND = 100.0
#: Angles, which accumulate over turns (heading in the kinematic model): 1e7 rad.
ANGLE_BOUND = 1.0e7


def rk4_step(
    derivative: Derivative,
    state: np.ndarray,
    command: Any,
    params: Any,
    dt: float,
    substeps: int = 1,
    project: Projection | None = None,
    bound: np.ndarray | None = None,
) -> np.ndarray:
    """Advance ``state`` by ``dt`` seconds with ``substeps`` RK4 steps of ``dt / substeps``.

    Args:
        derivative: pure function of (state, command, params).
        state: array ``(..., state_dim)``; not modified.
        command: held constant over the whole step.
        params: model parameters, passed through.
        dt: step length (s), > 0.
        substeps: number of equal RK4 sub-steps, >= 1.
        project: optional map applied after each sub-step to return the state to its manifold
            (the 6-DoF model renormalises its quaternion there).
        bound: optional per-entry bound ``(state_dim,)`` on ``|state|``: the model's physical
            bounds (each model's ``BOUNDS``).

    Raises:
        ValueError: on a non-positive ``dt`` or ``substeps``.
        FloatingPointError: if the new state holds a NaN or inf, or a value beyond ``bound``;
            the message names the offending indices of the leading axes, so a blow-up is never
            silent.
    """
    if not dt > 0:
        raise InputError(f"dt: got {dt!r}; allowed: a finite number > 0 (seconds)")
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps: got {substeps!r}; allowed: an integer >= 1")
    h = dt / substeps
    x = state
    for _ in range(int(substeps)):
        k1 = derivative(x, command, params)
        k2 = derivative(x + (0.5 * h) * k1, command, params)
        k3 = derivative(x + (0.5 * h) * k2, command, params)
        k4 = derivative(x + h * k3, command, params)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if project is not None:
            x = project(x)
    check_finite(x, "state", bound)
    return x


def check_finite(array: np.ndarray, name: str, bound: np.ndarray | None = None) -> None:
    """Raise ``FloatingPointError`` naming the leading indices where ``array`` is not finite or,
    given ``bound`` (broadcast against the last axis), where ``|array| > bound``."""
    finite = np.isfinite(array)
    ok = finite if bound is None else finite & (np.abs(array) <= bound)
    if ok.all():
        return
    bad = np.argwhere(~ok.reshape((*ok.shape[:-1], -1)).all(axis=-1)) if array.ndim else []
    where = [tuple(int(i) for i in row) for row in bad[:5]]
    what = "non-finite values" if not finite.all() else (
        "values beyond the physical bounds (|position| <= 2e7 m, |speed| <= 1500 m/s, "
        "|rate| <= 100 rad/s)")
    raise FloatingPointError(
        f"{name}: {what} at (batch, agent) indices {where}"
        f"{' and more' if len(bad) > 5 else ''}; the step was not applied"
    )
