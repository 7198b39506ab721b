"""Autopilots for the 6-DoF model: set-points in, actuator commands out, batched.

Three decoupled loops, run as discrete controllers at the control period under zero-order hold:

- **surge speed -> shaft speed**: feed-forward from the steady thrust = drag balance of the
  vehicle's own model, plus PI on the speed error;
- **yaw rate -> rudder**: feed-forward from the hull's steady turning gain, plus PI; gains are
  scheduled by 1 / U since the fin's yaw authority grows with speed;
- **heave rate -> stern planes**: the heave rate is produced by pitching (z_dot ~ -U sin theta):
  an outer PI turns the heave-rate error into a pitch set-point, an inner PD on pitch and pitch
  rate sets the stern plane (positive stern plane pitches the nose down).

Heading and depth set-points go through :func:`heading_to_yaw_rate` and
:func:`depth_to_heave_rate` (saturated proportional outer loops). The integrator states live in an
array ``(..., agents, 3)`` that the caller keeps, so the functions stay pure. Anti-windup: an
integrator does not grow while its actuator is saturated in the direction of the error.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..validation import InputError
from .fossen6dof import STATE, Fossen6DofParams
from .frames import quaternion_pitch, wrap_angle
from .layout import Layout

SETPOINT = Layout(
    fields=("surge_speed", "yaw_rate", "heave_rate"),
    units={"surge_speed": "m/s", "yaw_rate": "rad/s", "heave_rate": "m/s (down)"},
)
INTEGRATORS = Layout(fields=("speed", "yaw_rate", "heave_rate"))
_U, _W, _Q, _R = (STATE.index(n) for n in ("u", "w", "q", "r"))
_QUAT = STATE.slice("quaternion")


@dataclass(frozen=True)
class AutopilotGains:
    """Gains of the three loops; the defaults were tuned on the REMUS 100 (README, step responses).

    Attributes:
        speed_kp: shaft speed per surge-speed error (rpm per m/s).
        speed_ki: integral gain (rpm per m).
        yaw_rate_kp: rudder per yaw-rate error at the nominal speed (rad per rad/s).
        yaw_rate_ki: integral gain at the nominal speed (rad per rad).
        turning_gain: the non-dimensional turning gain K' = (r / delta) L / U that the rudder
            feed-forward assumes (-). The REMUS 100 model's steady value is 0.357 (15 deg rudder,
            2.5 m/s); the default 1.0 makes the feed-forward supply about a third of the steady
            rudder and the PI the rest, which removes most of the hull's yaw-rate overshoot
            (43 % with the full feed-forward, 9 % with this one).
        nominal_speed: speed at which the yaw gains hold; they scale with nominal_speed / U (m/s).
        min_schedule_speed: the schedule's U is never taken below this (m/s).
        heave_ki: pitch set-point per integrated heave-rate error (rad per m).
        heave_kp: pitch set-point per heave-rate error (rad per m/s).
        max_pitch_deg: limit on the pitch set-point (deg).
        pitch_kp: stern plane per pitch error (rad per rad).
        pitch_kd: stern plane per pitch rate (rad per rad/s).
        heading_kp: yaw-rate set-point per heading error (1/s), for heading_to_yaw_rate.
        max_yaw_rate_deg: limit of heading_to_yaw_rate (deg/s).
        depth_kp: heave-rate set-point per depth error (1/s), for depth_to_heave_rate.
        max_heave_rate: limit of depth_to_heave_rate (m/s).
    """

    speed_kp: float = 300.0
    speed_ki: float = 30.0
    yaw_rate_kp: float = 1.5
    yaw_rate_ki: float = 2.0
    turning_gain: float = 1.0
    nominal_speed: float = 2.0
    min_schedule_speed: float = 0.5
    heave_kp: float = 0.6
    heave_ki: float = 0.3
    max_pitch_deg: float = 30.0
    pitch_kp: float = 1.5
    pitch_kd: float = 1.0
    heading_kp: float = 0.4
    max_yaw_rate_deg: float = 8.0
    depth_kp: float = 0.25
    max_heave_rate: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"{f.name}: got {value!r}; allowed: a finite number >= 0")
        for name in ("nominal_speed", "min_schedule_speed", "max_pitch_deg"):
            if getattr(self, name) <= 0:
                raise InputError(f"{name}: got {getattr(self, name)!r}; allowed: > 0")


def steady_rpm(params: Fossen6DofParams, speed: np.ndarray) -> np.ndarray:
    """Shaft speed (rpm) at which thrust balances drag in steady straight running at ``speed``.

    Solves (1 - t) rho D^4 (K_T0 n^2 + dK_T/dJ (w U / D) n) = 1/2 rho S C_D0 U^2 + D_11(U) U for n
    (rev/s), with the model's own coefficients, so it is exact for the model at zero angle of
    attack; negative speeds get the mirrored (astern) value.
    """
    u = np.abs(np.asarray(speed, dtype=float))
    drag = params.half_rho_lift_area * params.zero_lift_drag * u * u + params.linear_damping[
        ..., 0
    ] * np.exp(-params.linear_damping_decay * u) * u
    scale = (1 - params.thrust_deduction) * params.prop_thrust_factor
    a = scale * params.kt0
    b = scale * params.kt_slope * params.wake_factor * u / params.prop_diameter
    n = (-b + np.sqrt(b * b + 4 * a * drag)) / (2 * a)
    return np.sign(speed) * np.minimum(60.0 * n, params.rpm_max)


def heave_rate(state: np.ndarray) -> np.ndarray:
    """NED down velocity z_dot (m/s) of each vehicle."""
    q = state[..., _QUAT]
    w_, x_, y_, z_ = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r31 = 2 * (x_ * z_ - y_ * w_)
    r32 = 2 * (y_ * z_ + x_ * w_)
    r33 = 1 - 2 * (x_ * x_ + y_ * y_)
    return r31 * state[..., _U] + r32 * state[..., STATE.index("v")] + r33 * state[..., _W]


def autopilot_command(
    setpoint: np.ndarray,
    state: np.ndarray,
    integrators: np.ndarray,
    params: Fossen6DofParams,
    gains: AutopilotGains,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Actuator command ``(..., agents, 3)`` and the updated integrator states.

    Args:
        setpoint: ``(..., agents, 3)``: surge speed (m/s), yaw rate (rad/s), heave rate (m/s down).
        state: the vehicles' 6-DoF states ``(..., agents, 16)``.
        integrators: ``(..., agents, 3)``, start at zeros; not modified.
        params: the vehicles' parameters (limits and feed-forward).
        gains: loop gains.
        dt: control period (s), the integration step of the integrators.
    """
    return autopilot_from_measurements(
        setpoint, state[..., _U], quaternion_pitch(state[..., _QUAT]), state[..., _Q],
        state[..., _R], heave_rate(state), integrators, params, gains, dt)


def autopilot_from_measurements(
    setpoint: np.ndarray,
    surge: np.ndarray,
    pitch: np.ndarray,
    pitch_rate: np.ndarray,
    yaw_rate: np.ndarray,
    heave: np.ndarray,
    integrators: np.ndarray,
    params: Fossen6DofParams,
    gains: AutopilotGains,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`autopilot_command` from what the loops measure: surge speed u (m/s), pitch theta
    (rad), pitch rate q and yaw rate r (rad/s) and the NED heave rate (m/s down), each
    ``(..., agents)``. A policy that sees these in its observation runs the same autopilot."""
    u, q, r = surge, pitch_rate, yaw_rate
    u_d, r_d, zdot_d = setpoint[..., 0], setpoint[..., 1], setpoint[..., 2]
    i_speed, i_yaw, i_heave = integrators[..., 0], integrators[..., 1], integrators[..., 2]

    # Surge speed -> rpm.
    e_speed = u_d - u
    rpm_raw = steady_rpm(params, u_d) + gains.speed_kp * e_speed + gains.speed_ki * i_speed
    rpm = np.clip(rpm_raw, 0.0, params.rpm_max)
    i_speed = i_speed + np.where(rpm_raw == rpm, e_speed, 0.0) * dt

    # Yaw rate -> rudder, gain-scheduled on speed.
    speed = np.maximum(np.abs(u), gains.min_schedule_speed)
    schedule = gains.nominal_speed / speed
    length = params.hull_length
    e_yaw = r_d - r
    rudder_raw = (
        r_d * length / (gains.turning_gain * speed)
        + schedule * (gains.yaw_rate_kp * e_yaw + gains.yaw_rate_ki * i_yaw)
    )
    rudder = np.clip(rudder_raw, -params.rudder_max, params.rudder_max)
    i_yaw = i_yaw + np.where(rudder_raw == rudder, e_yaw, 0.0) * dt

    # Heave rate -> pitch set-point -> stern plane.
    max_pitch = np.radians(gains.max_pitch_deg)
    ratio = np.clip(zdot_d / speed, -np.sin(max_pitch), np.sin(max_pitch))
    e_heave = zdot_d - heave
    theta_raw = -np.arcsin(ratio) - gains.heave_kp * e_heave - gains.heave_ki * i_heave
    theta_d = np.clip(theta_raw, -max_pitch, max_pitch)
    stern_raw = -gains.pitch_kp * (theta_d - pitch) + gains.pitch_kd * q
    stern = np.clip(stern_raw, -params.stern_max, params.stern_max)
    unsaturated = (theta_raw == theta_d) & (stern_raw == stern)
    i_heave = i_heave + np.where(unsaturated, e_heave, 0.0) * dt

    command = np.stack((rudder, stern, rpm), axis=-1)
    return command, np.stack((i_speed, i_yaw, i_heave), axis=-1)


def heading_to_yaw_rate(
    heading: np.ndarray, desired_heading: np.ndarray, gains: AutopilotGains
) -> np.ndarray:
    """Saturated proportional heading loop: yaw-rate set-point (rad/s)."""
    limit = np.radians(gains.max_yaw_rate_deg)
    return np.clip(gains.heading_kp * wrap_angle(desired_heading - heading), -limit, limit)


def depth_to_heave_rate(
    depth: np.ndarray, desired_depth: np.ndarray, gains: AutopilotGains
) -> np.ndarray:
    """Saturated proportional depth loop: heave-rate set-point (m/s, down)."""
    return np.clip(
        gains.depth_kp * (desired_depth - depth), -gains.max_heave_rate, gains.max_heave_rate
    )
