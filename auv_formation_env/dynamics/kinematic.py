"""The paper's simplified vehicle (Eq. 11), its hand point (Eq. 12) and feedback linearisation
(Eq. 13-14).

State ``(x, y, psi, v, r, z, vz)``: centre-of-gravity position in NED (m), heading (rad), horizontal
speed (m/s), yaw rate (rad/s), depth (m, down) and heave rate (m/s). Command ``(v0, r0, vz0)``: the
speed, yaw-rate and heave-rate set-points that first-order lags with time constants
``lambda_v, lambda_r, lambda_z`` (s) follow. Parameters are per-agent arrays, so a heterogeneous
fleet is different values, not different classes.

The hand point sits ``d`` metres ahead of the centre of gravity. Differentiating it twice gives
``[x_f'', y_f''] = M(psi) [v', r'] + b(v, r, psi)`` with ``M = [[cos, -d sin], [sin, d cos]]``;
Eq. 13-14 choose (v0, r0) so that the hand point obeys the double integrator of Eq. 15 exactly.
The paper never states d or the lambdas; the defaults live in the scenario presets.

Limits. The paper's model has none: a constant acceleration drives v without bound, and Eq. 13-14
then ask for r0 ~ r^2, which runs away. :class:`KinematicParams` therefore carries speed, yaw-rate
and heave-rate limits; the command is saturated (:func:`saturate`, v0 in [min_speed, max_speed],
|r0| <= max_yaw_rate, |vz0| <= max_heave_rate) before the lags see it, so a state that starts
within the limits stays within them, since first-order lags never overshoot their input.
Within the limits Eq. 13-14 stay exact; at a limit the hand point no longer follows Eq. 15.
The default limits are infinite, the paper's model; the scenario's ``limits`` field sets them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import InputError
from .integrate import ANGLE_BOUND, POSITION_BOUND, RATE_BOUND, SPEED_BOUND
from .layout import Layout

STATE = Layout(
    fields=("x", "y", "psi", "v", "r", "z", "vz"),
    units={"x": "m", "y": "m", "psi": "rad", "v": "m/s", "r": "rad/s", "z": "m", "vz": "m/s"},
)
COMMAND = Layout(fields=("v0", "r0", "vz0"), units={"v0": "m/s", "r0": "rad/s", "vz0": "m/s"})
_X, _Y, _PSI, _V, _R, _Z, _VZ = (STATE.index(n) for n in STATE.fields)
#: Physical bounds on |state| for the integrator's guard (see :mod:`.integrate`).
BOUNDS = np.array([POSITION_BOUND, POSITION_BOUND, ANGLE_BOUND, SPEED_BOUND, RATE_BOUND,
                   POSITION_BOUND, SPEED_BOUND])


@dataclass(frozen=True)
class KinematicParams:
    """Per-agent parameters; each field broadcasts against the state's leading ``(batch, agents)``.

    Attributes:
        lambda_v: surge-speed time constant (s), > 0.
        lambda_r: yaw-rate time constant (s), > 0.
        lambda_z: heave-rate time constant (s), > 0.
        hand_distance: hand-point distance d ahead of the centre of gravity (m), > 0; the
            linearisation of Eq. 13 is singular at d = 0.
        max_speed: upper limit of the speed command v0 (m/s), > 0; inf for none.
        min_speed: lower limit of v0 (m/s), < max_speed; -inf for none (the paper's model
            may reverse), 0 for a vehicle that cannot.
        max_yaw_rate: limit of |r0| (rad/s), > 0; inf for none.
        max_heave_rate: limit of |vz0| (m/s), > 0; inf for none.
    """

    lambda_v: np.ndarray
    lambda_r: np.ndarray
    lambda_z: np.ndarray
    hand_distance: np.ndarray
    max_speed: np.ndarray | float = np.inf
    min_speed: np.ndarray | float = -np.inf
    max_yaw_rate: np.ndarray | float = np.inf
    max_heave_rate: np.ndarray | float = np.inf

    def __post_init__(self) -> None:
        for name in ("lambda_v", "lambda_r", "lambda_z", "hand_distance"):
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise InputError(f"{name}: got {value.tolist()}; allowed: finite values > 0")
            object.__setattr__(self, name, value)
        for name in ("max_speed", "max_yaw_rate", "max_heave_rate"):
            value = np.asarray(getattr(self, name), dtype=float)
            if np.any(np.isnan(value)) or np.any(value <= 0):
                raise InputError(f"{name}: got {value.tolist()}; allowed: values > 0 (inf for "
                                 "no limit)")
            object.__setattr__(self, name, value)
        low = np.asarray(self.min_speed, dtype=float)
        if np.any(np.isnan(low)) or np.any(low >= self.max_speed):
            raise InputError(f"min_speed: got {low.tolist()}; allowed: below max_speed "
                             f"({self.max_speed.tolist()}), -inf for no limit")
        object.__setattr__(self, "min_speed", low)

    @property
    def limited(self) -> bool:
        """Whether any limit is finite (else :func:`saturate` is the identity)."""
        return bool(np.isfinite(self.max_speed).any() or np.isfinite(self.min_speed).any()
                    or np.isfinite(self.max_yaw_rate).any()
                    or np.isfinite(self.max_heave_rate).any())

    @classmethod
    def uniform(
        cls,
        n_agents: int,
        lambda_v: float = 1.0,
        lambda_r: float = 0.5,
        lambda_z: float = 1.0,
        hand_distance: float = 0.5,
    ) -> KinematicParams:
        """A homogeneous fleet of ``n_agents`` with the same values."""
        full = lambda value: np.full(n_agents, float(value))  # noqa: E731
        return cls(full(lambda_v), full(lambda_r), full(lambda_z), full(hand_distance))


def saturate(command: np.ndarray, params: KinematicParams) -> tuple[np.ndarray, ...]:
    """The command ``(v0, r0, vz0)`` clipped to the vehicle's limits, as three arrays."""
    v0, r0, vz0 = (command[..., COMMAND.index(name)] for name in COMMAND.fields)
    if not params.limited:
        return v0, r0, vz0
    return (np.minimum(np.maximum(v0, params.min_speed), params.max_speed),
            np.minimum(np.maximum(r0, -params.max_yaw_rate), params.max_yaw_rate),
            np.minimum(np.maximum(vz0, -params.max_heave_rate), params.max_heave_rate))


def derivative(
    state: np.ndarray, command: np.ndarray, params: KinematicParams
) -> np.ndarray:
    """Eq. 11: unicycle kinematics with first-order speed, yaw-rate and heave-rate response; the
    command is first saturated at the vehicle's limits (:func:`saturate`)."""
    psi, v, r, vz = state[..., _PSI], state[..., _V], state[..., _R], state[..., _VZ]
    v0, r0, vz0 = saturate(command, params)
    return np.stack(
        (
            v * np.cos(psi),
            v * np.sin(psi),
            r,
            (v0 - v) / params.lambda_v,
            (r0 - r) / params.lambda_r,
            vz,
            (vz0 - vz) / params.lambda_z,
        ),
        axis=-1,
    )


def hand_point(state: np.ndarray, params: KinematicParams) -> np.ndarray:
    """Eq. 12: hand-point position ``(x_f, y_f, z)`` and velocity ``(vx, vy, vz)``, ``(..., 6)``.

    The result is in the double integrator's state layout, so the two models compare directly.
    """
    psi, v, r = state[..., _PSI], state[..., _V], state[..., _R]
    d = params.hand_distance
    c, s = np.cos(psi), np.sin(psi)
    return np.stack(
        (
            state[..., _X] + d * c,
            state[..., _Y] + d * s,
            state[..., _Z],
            v * c - d * r * s,
            v * s + d * r * c,
            state[..., _VZ],
        ),
        axis=-1,
    )


def linearising_command(
    state: np.ndarray, acceleration: np.ndarray, params: KinematicParams
) -> np.ndarray:
    """Eq. 13-14: the command (v0, r0, vz0) that gives the hand point the acceleration (ux, uy, uz),
    before saturation (:func:`derivative` applies the vehicle's limits).

    ``[v0, r0] = [v, r] + diag(lambda_v, lambda_r) M^-1 [ux + v r sin + d r^2 cos,
    uy - v r cos + d r^2 sin]`` and ``vz0 = vz + lambda_z uz``; ``M^-1`` is written out
    (``det M = d``).
    """
    psi, v, r, vz = state[..., _PSI], state[..., _V], state[..., _R], state[..., _VZ]
    ux, uy, uz = acceleration[..., 0], acceleration[..., 1], acceleration[..., 2]
    d = params.hand_distance
    c, s = np.cos(psi), np.sin(psi)
    bx = ux + v * r * s + d * r * r * c
    by = uy - v * r * c + d * r * r * s
    v_dot = c * bx + s * by
    r_dot = (-s * bx + c * by) / d
    return np.stack(
        (v + params.lambda_v * v_dot, r + params.lambda_r * r_dot, vz + params.lambda_z * uz),
        axis=-1,
    )


def hand_point_derivative(
    state: np.ndarray, acceleration: np.ndarray, params: KinematicParams
) -> np.ndarray:
    """Eq. 11 closed with Eq. 13-14, evaluated continuously; the input is the hand-point
    acceleration.

    The environment's ``acceleration`` action level integrates this, so within a control step the
    inner loop tracks the commanded acceleration exactly (Eq. 15 holds to integration accuracy),
    rather than holding (v0, r0) constant over the step.
    """
    return derivative(state, linearising_command(state, acceleration, params), params)
