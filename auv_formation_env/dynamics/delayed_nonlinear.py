"""The heterogeneous vehicle of the paper's §3.2 (Eq. 29), a delay-differential model.

Eq. 29 reads ``x_i' = -C x_i + A f_i(x_i) + B f_i(x_i(t - tau_i)) + u_i`` with ``x_i, u_i`` in
R^n. The paper never says what ``x_i`` is for a vehicle; here it is the NED velocity (n = 3), so
``u_i`` is an acceleration (the environment's acceleration-level action) and the position is its
integral:

    p' = v
    v' = -C_i v + A f(v) + B f(v(t - tau_i)) + u

- ``C_i = c_i I``: linear damping (1/s), one value per vehicle: the heterogeneity (the paper's
  §4.2 varies C alone between vehicles);
- ``f(v) = tanh(v / SPEED_SCALE)`` per axis: a saturating nonlinearity (dimensionless), so
  ``A`` and ``B`` are in m/s^2;
- ``tau_i`` (s): the vehicle's own state delay, one per vehicle, a whole number of integration
  steps ``h = dt / substeps`` and at least one step.

The paper gives no values for any of these; the preset's choices are documented there. Before
t = 0 the velocity is held at its initial value (the usual constant initial function of a
delay equation).

State layout ``(..., 6 + 3 * (lag_max + 1))``: position (3), velocity (3), then the velocity
history ``v(t - h), v(t - 2h), ..., v(t - (lag_max + 1) h)``, newest first. Integration is RK4
by the method of steps: the delayed velocity at the stage times ``t``, ``t + h/2`` and ``t + h``
is read from the history, the half-step value by quadratic interpolation through three stored
points. Measured against a method-of-steps reference (scipy DOP853, tolerance 1e-12) the error is
second order overall: the interpolation is O(h^3) where the velocity is smooth, but the constant
initial function leaves a kink at t = 0 that the one step straddling it sees at O(h^2)
(tests/dynamics/test_delayed_nonlinear.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import InputError
from .integrate import POSITION_BOUND, SPEED_BOUND, check_finite
from .layout import Layout

#: Longest state delay, in integration steps: the state holds the velocity history of each of
#: them (3 float64 per step and vehicle, 240 MB per vehicle at the bound).
MAX_HISTORY = 10_000_000
#: Speed that scales the tanh nonlinearity (m/s); a choice, the paper gives no f_i.
SPEED_SCALE = 1.0
#: The state's leading entries (NED): position and velocity; the stored velocity history
#: follows, three entries per step back, from :data:`HISTORY_START` on.
STATE_HEAD = Layout(
    fields=("x", "y", "z", "vx", "vy", "vz"),
    groups={"position": ("x", "y", "z"), "velocity": ("vx", "vy", "vz")},
    units={"x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s"},
)
_POSITION, _VELOCITY = STATE_HEAD.slice("position"), STATE_HEAD.slice("velocity")
HISTORY_START = STATE_HEAD.size
#: Quadratic-interpolation weights of v at the midpoint between history entries L and L - 1,
#: from the entries L + 1, L and L - 1 (Lagrange through nodes at -1, 0, +1, evaluated at 1/2).
_MIDPOINT_WEIGHTS = (-0.125, 0.75, 0.375)


def check_state_delay(state_delay, step: float) -> np.ndarray:
    """The lags ``tau_i / h`` as integers; ``ValueError`` unless every tau_i is a whole number
    (>= 1) of integration steps ``h``."""
    delay = np.asarray(state_delay, dtype=float)
    lag = np.rint(delay / step)
    if not np.all(lag <= MAX_HISTORY):  # the state carries the velocity history of every step
        raise InputError(f"state_delay: got {delay.tolist()} s, up to {np.max(lag):.3g} steps "
                         f"of {step:g} s; allowed: at most {MAX_HISTORY:.0e} integration steps "
                         f"({MAX_HISTORY * step:.3g} s here; the state keeps 24 bytes per step "
                         "per vehicle)")
    if np.any(lag < 1) or np.any(np.abs(lag * step - delay) > 1e-9 * np.maximum(delay, 1)):
        raise InputError(f"state_delay: got {delay.tolist()} s; allowed: whole multiples "
                         f"(>= 1) of the integration step dt / substeps = {step:g} s")
    return lag.astype(int)


def nonlinearity(velocity: np.ndarray) -> np.ndarray:
    """f(v) of Eq. 29, per axis (dimensionless)."""
    return np.tanh(velocity / SPEED_SCALE)


@dataclass(frozen=True)
class DelayedNonlinearParams:
    """Per-vehicle parameters, arrays shaped ``(agents,)``.

    Attributes:
        damping: c_i of C = c_i I (1/s).
        gain: A (m/s^2), the instantaneous nonlinear term.
        delayed_gain: B (m/s^2), the delayed nonlinear term.
        lag: tau_i / h, whole integration steps (>= 1).
        step: h, the integration step (s).
    """

    damping: np.ndarray
    gain: np.ndarray
    delayed_gain: np.ndarray
    lag: np.ndarray
    step: float

    @classmethod
    def build(cls, damping, gain, delayed_gain, state_delay, step: float):
        """Validate and convert; ``state_delay`` (s) must be whole steps of ``step``."""
        return cls(np.asarray(damping, float), np.asarray(gain, float),
                   np.asarray(delayed_gain, float), check_state_delay(state_delay, step),
                   float(step))

    @property
    def history_length(self) -> int:
        """Stored past velocities: one beyond the longest lag, for the interpolation."""
        return int(self.lag.max()) + 1


def state_size(params: DelayedNonlinearParams) -> int:
    return 6 + 3 * params.history_length


def initial_state(position: np.ndarray, velocity: np.ndarray,
                  params: DelayedNonlinearParams) -> np.ndarray:
    """``(..., agents, state_size)`` with the history filled with the initial velocity."""
    position, velocity = np.broadcast_arrays(np.asarray(position, float),
                                             np.asarray(velocity, float))
    history = np.broadcast_to(velocity[..., None, :],
                              (*velocity.shape[:-1], params.history_length, 3))
    return np.concatenate((position, velocity, history.reshape(*velocity.shape[:-1], -1)),
                          axis=-1)


def acceleration(velocity, delayed_velocity, command, params: DelayedNonlinearParams):
    """v' of Eq. 29 given the delayed velocity; shapes ``(..., agents, 3)``."""
    c = params.damping[:, None]
    return (-c * velocity + params.gain[:, None] * nonlinearity(velocity)
            + params.delayed_gain[:, None] * nonlinearity(delayed_velocity) + command)


def _delayed(history: np.ndarray, lag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """v(t - tau), v(t - tau + h/2), v(t - tau + h) from ``history`` ``(..., agents, H + 1, 3)``
    whose entry 0 is v(t); per-agent lags, gathered without a loop."""
    agents = np.arange(lag.size)
    at = history[..., agents, lag, :]
    newer = history[..., agents, lag - 1, :]
    older = history[..., agents, lag + 1, :]
    w_old, w_at, w_new = _MIDPOINT_WEIGHTS
    return at, w_old * older + w_at * at + w_new * newer, newer


def step(state: np.ndarray, command: np.ndarray, params: DelayedNonlinearParams,
         substeps: int = 1) -> np.ndarray:
    """Advance by ``substeps`` RK4 steps of ``params.step`` with the command held; a new array.

    Raises ``FloatingPointError`` naming the vehicles if the new state is not finite or beyond
    the physical bounds (|position| <= 2e7 m, |velocity| <= 1500 m/s, see :mod:`.integrate`)."""
    h = params.step
    lead = state.shape[:-1]
    x = state
    for _ in range(int(substeps)):
        p, v = x[..., _POSITION], x[..., _VELOCITY]
        past = x[..., HISTORY_START:].reshape(*lead, params.history_length, 3)
        history = np.concatenate((v[..., None, :], past), axis=-2)
        now, mid, end = _delayed(history, params.lag)
        k1v = acceleration(v, now, command, params)
        v2 = v + 0.5 * h * k1v
        k2v = acceleration(v2, mid, command, params)
        v3 = v + 0.5 * h * k2v
        k3v = acceleration(v3, mid, command, params)
        v4 = v + h * k3v
        k4v = acceleration(v4, end, command, params)
        p_new = p + (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)
        v_new = v + (h / 6.0) * (k1v + 2.0 * (k2v + k3v) + k4v)
        x = np.concatenate((p_new, v_new, history[..., :-1, :].reshape(*lead, -1)), axis=-1)
    bound = np.full(x.shape[-1], SPEED_BOUND)
    bound[_POSITION] = POSITION_BOUND
    check_finite(x, "state", bound)
    return x
