"""One control step of a 6-DoF fleet, compiled: the fleet's set-point map and autopilot
(:mod:`auv_formation_env.core.fleet`, :mod:`auv_formation_env.dynamics.autopilot`), RK4 over the
sub-steps with the quaternion renormalised after each, the bound guard, and the outputs the
physics reads (broadcast position and NED velocity, attitude block), in one call over
``(worlds, vehicles)``. The integration runs in lanes (:data:`~.torpedo.CHUNK` vehicles of one
agent index in consecutive worlds, see :mod:`.torpedo`); the autopilot and the outputs, a few
libm calls each, run one vehicle at a time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .torpedo import (
    CD0,
    CHUNK,
    CMD,
    D1,
    DECAY,
    DIA,
    HRLA,
    K1,
    K2,
    K3,
    KT0,
    KTF,
    KTS,
    LEN,
    NMAX,
    OUT,
    RMAX,
    ROWS,
    SMAX,
    TDED,
    WAKE,
    X,
    Y,
    at,
    derivative_lanes,
    rotation,
)

#: Action levels, as integers for the kernel.
ACTUATOR, VELOCITY, ACCELERATION = 0, 1, 2
#: Gain vector, in this order (``AutopilotGains`` field names; angles already in radians).
GAINS = ("speed_kp", "speed_ki", "yaw_rate_kp", "yaw_rate_ki", "turning_gain", "nominal_speed",
         "min_schedule_speed", "heave_kp", "heave_ki", "max_pitch", "sin_max_pitch",
         "pitch_kp", "pitch_kd", "heading_kp", "max_yaw_rate")
#: Scenario settings vector: max_speed (m/s), max yaw rate (rad/s), max heave rate (m/s),
#: max acceleration (m/s^2), lead time of the acceleration level (s), dt (s).
SETTINGS = ("max_speed", "max_yaw_rate", "max_heave_rate", "max_acceleration", "lead_time", "dt")


def pack_gains(gains) -> np.ndarray:
    """The kernel's gain vector from ``AutopilotGains``; radians converted as the reference."""
    values = {name: getattr(gains, name) for name in GAINS if hasattr(gains, name)}
    values["max_pitch"] = float(np.radians(gains.max_pitch_deg))
    values["sin_max_pitch"] = float(np.sin(values["max_pitch"]))
    values["max_yaw_rate"] = float(np.radians(gains.max_yaw_rate_deg))
    return np.array([values[name] for name in GAINS], dtype=float)


@njit(cache=True, error_model="numpy", inline="always")
def _clip(x, low, high):
    return min(max(x, low), high)


@njit(cache=True, error_model="numpy", inline="always")
def _steady_rpm(c, speed):
    """``steady_rpm`` of one vehicle (rpm)."""
    u = abs(speed)
    drag = c[HRLA] * c[CD0] * u * u + c[D1] * math.exp(-c[DECAY] * u) * u
    scale = (1 - c[TDED]) * c[KTF]
    a = scale * c[KT0]
    b = scale * c[KTS] * c[WAKE] * u / c[DIA]
    n = (-b + math.sqrt(b * b + 4 * a * drag)) / (2 * a)
    sign = 1.0 if speed > 0 else (-1.0 if speed < 0 else 0.0)
    return sign * min(60.0 * n, c[NMAX])


@njit(cache=True, error_model="numpy", inline="always")
def _wrap(angle):
    two_pi = 2 * np.pi
    return np.pi - (np.pi - angle) % two_pi


@njit(cache=True, error_model="numpy", inline="always")
def _command(x, action, level, c, g, s):
    """Actuator command (rudder, stern, rpm) and new integrators of one vehicle state ``x``
    (19,): the fleet's ``step`` up to RK4."""
    if level == ACTUATOR:
        return (action[0] * c[RMAX], action[1] * c[SMAX], (action[2] + 1) / 2 * c[NMAX],
                x[16], x[17], x[18])
    integ = x[16:19]
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    u, v, w = x[7], x[8], x[9]
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
    if level == VELOCITY:
        u_d = (action[0] + 1) / 2 * s[0]
        r_d = action[1] * s[1]
        zdot_d = action[2] * s[2]
    else:
        vn = r11 * u + r12 * v + r13 * w
        ve = r21 * u + r22 * v + r23 * w
        vd = r31 * u + r32 * v + r33 * w
        heading = math.atan2(2 * (qx * qy + qz * qw), 1 - 2 * (qy * qy + qz * qz))
        t0 = vn + action[0] * s[3] * s[4]
        t1 = ve + action[1] * s[3] * s[4]
        t2 = vd + action[2] * s[3] * s[4]
        desired = math.atan2(t1, t0)
        u_d = min(math.hypot(t0, t1), s[0])
        r_d = _clip(g[13] * _wrap(desired - heading), -g[14], g[14])
        zdot_d = _clip(t2, -s[2], s[2])
    q, r = x[11], x[12]
    pitch = -math.asin(_clip(2 * (qx * qz - qy * qw), -1.0, 1.0))
    heave = r31 * u + r32 * v + r33 * w
    dt = s[5]
    # Surge speed -> rpm.
    e_speed = u_d - u
    rpm_raw = _steady_rpm(c, u_d) + g[0] * e_speed + g[1] * integ[0]
    rpm = _clip(rpm_raw, 0.0, c[NMAX])
    speed_integ = integ[0] + (e_speed if rpm_raw == rpm else 0.0) * dt
    # Yaw rate -> rudder, gain-scheduled on speed.
    speed = max(abs(u), g[6])
    schedule = g[5] / speed
    e_yaw = r_d - r
    rudder_raw = r_d * c[LEN] / (g[4] * speed) + schedule * (g[2] * e_yaw + g[3] * integ[1])
    rudder = _clip(rudder_raw, -c[RMAX], c[RMAX])
    yaw_integ = integ[1] + (e_yaw if rudder_raw == rudder else 0.0) * dt
    # Heave rate -> pitch set-point -> stern plane.
    ratio = _clip(zdot_d / speed, -g[10], g[10])
    e_heave = zdot_d - heave
    theta_raw = -math.asin(ratio) - g[7] * e_heave - g[8] * integ[2]
    theta_d = _clip(theta_raw, -g[9], g[9])
    stern_raw = -g[11] * (theta_d - pitch) + g[12] * q
    stern = _clip(stern_raw, -c[SMAX], c[SMAX])
    unsaturated = theta_raw == theta_d and stern_raw == stern
    heave_integ = integ[2] + (e_heave if unsaturated else 0.0) * dt
    return rudder, stern, rpm, speed_integ, yaw_integ, heave_integ


@njit(cache=True, error_model="numpy", inline="always")
def _copy(s, m, dst, src):
    for i in range(16):
        for k in range(m):
            s[at(dst + i, k)] = s[at(src + i, k)]


@njit(cache=True, error_model="numpy", inline="always")
def _stage_input(s, m, scale, stage):
    """Y = X + scale * OUT, keeping OUT as RK4 stage ``stage``."""
    for i in range(16):
        for k in range(m):
            s[at(stage + i, k)] = s[at(OUT + i, k)]
            s[at(Y + i, k)] = s[at(X + i, k)] + scale * s[at(OUT + i, k)]


@njit(cache=True, error_model="numpy")
def _advance_lanes(s, m, c, mrb, minv, cur, h, substeps):
    """RK4 with the quaternion renormalised after each sub-step (``rk4_step`` + ``normalise``)
    on the lanes' ``X`` rows, with the command in the ``CMD`` rows; the same operations in the
    same order as the reference, so the same rounding."""
    for _ in range(substeps):
        _copy(s, m, Y, X)
        derivative_lanes(s, m, c, mrb, minv, cur)
        _stage_input(s, m, 0.5 * h, K1)
        derivative_lanes(s, m, c, mrb, minv, cur)
        _stage_input(s, m, 0.5 * h, K2)
        derivative_lanes(s, m, c, mrb, minv, cur)
        _stage_input(s, m, h, K3)
        derivative_lanes(s, m, c, mrb, minv, cur)
        sixth = h / 6.0
        for i in range(16):
            for k in range(m):
                s[at(X + i, k)] = s[at(X + i, k)] + sixth * (
                    s[at(K1 + i, k)] + 2.0 * (s[at(K2 + i, k)] + s[at(K3 + i, k)])
                    + s[at(OUT + i, k)])
        for k in range(m):
            norm = math.sqrt(s[at(X + 3, k)] * s[at(X + 3, k)] + s[at(X + 4, k)] * s[at(X + 4, k)]
                             + s[at(X + 5, k)] * s[at(X + 5, k)]
                             + s[at(X + 6, k)] * s[at(X + 6, k)])
            for i in range(3, 7):
                s[at(X + i, k)] = s[at(X + i, k)] / norm


@njit(cache=True, error_model="numpy")
def _lanes(a, b0, m, state, actions, level, c, mrb, minv, cur, gains, settings, substeps,
           bounds, new_state, pv, attitude, s):
    """Agent ``a`` of worlds ``b0 .. b0 + m - 1``; returns how many are beyond their bounds or
    not finite."""
    ca = c[a]
    for k in range(m):
        x = state[b0 + k, a]
        cmd0, cmd1, cmd2, i0, i1, i2 = _command(x, actions[b0 + k, a], level, ca, gains, settings)
        new_state[b0 + k, a, 16], new_state[b0 + k, a, 17], new_state[b0 + k, a, 18] = i0, i1, i2
        s[at(CMD, k)], s[at(CMD + 1, k)], s[at(CMD + 2, k)] = cmd0, cmd1, cmd2
        for i in range(16):
            s[at(X + i, k)] = x[i]
    _advance_lanes(s, m, ca, mrb[a], minv[a], cur[a], settings[5] / substeps, substeps)
    bad = 0
    for k in range(m):
        out = new_state[b0 + k, a]
        ok = True
        for i in range(16):
            out[i] = s[at(X + i, k)]
            if not abs(out[i]) <= bounds[i]:  # False for NaN and inf too
                ok = False
        if not ok:
            bad += 1
        outputs(out, pv[b0 + k, a], attitude[b0 + k, a])
    return bad


@njit(cache=True, error_model="numpy")
def step(state, actions, level, c, mrb, minv, cur, gains, settings, substeps, bounds,
         new_state, pv, attitude):
    """Advance ``state`` ``(worlds, vehicles, 19)`` (16 vehicle entries, 3 integrators) by one
    control step into ``new_state``; fill ``pv`` and ``attitude`` ``(worlds, vehicles, 6)``.
    Returns how many vehicles hold a non-finite or out-of-bound entry (0: all well)."""
    s = np.empty(ROWS * CHUNK)
    worlds, agents = state.shape[0], state.shape[1]
    bad = 0
    for a in range(agents):
        for b0 in range(0, worlds, CHUNK):
            bad += _lanes(a, b0, min(CHUNK, worlds - b0), state, actions, level, c, mrb, minv,
                          cur, gains, settings, substeps, bounds, new_state, pv, attitude, s)
    return bad


@njit(cache=True, error_model="numpy", parallel=True)
def step_parallel(state, actions, level, c, mrb, minv, cur, gains, settings, substeps, bounds,
                  new_state, pv, attitude):
    """:func:`step` with the lane groups spread over numba's threads
    (``AUV_FORMATION_THREADS``); each vehicle is computed alone, so the results do not depend
    on the thread count."""
    worlds, agents = state.shape[0], state.shape[1]
    groups = -(-worlds // CHUNK)
    bad = 0
    for g in prange(agents * groups):
        a, b0 = g // groups, (g % groups) * CHUNK
        bad += _lanes(a, b0, min(CHUNK, worlds - b0), state, actions, level, c, mrb, minv,
                      cur, gains, settings, substeps, bounds, new_state, pv, attitude,
                      np.empty(ROWS * CHUNK))
    return bad


@njit(cache=True, error_model="numpy", inline="always")
def outputs(x, pv, attitude):
    """``position_velocity`` and ``attitude`` of one vehicle state (16,)."""
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    u, v, w = x[7], x[8], x[9]
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
    pv[0], pv[1], pv[2] = x[0], x[1], x[2]
    pv[3] = r11 * u + r12 * v + r13 * w
    pv[4] = r21 * u + r22 * v + r23 * w
    pv[5] = r31 * u + r32 * v + r33 * w
    norm = max(math.hypot(r11, r21), 1e-12)
    attitude[0] = r11 / norm
    attitude[1] = r21 / norm
    attitude[2] = -math.asin(_clip(2 * (qx * qz - qy * qw), -1.0, 1.0))
    attitude[3] = u
    attitude[4] = x[12]
    attitude[5] = x[11]


@njit(cache=True, error_model="numpy")
def outputs_all(state, pv, attitude):
    """:func:`outputs` over ``(worlds, vehicles, >= 16)`` (after a reset)."""
    for b in range(state.shape[0]):
        for a in range(state.shape[1]):
            outputs(state[b, a], pv[b, a], attitude[b, a])
