"""One control step of a 6-DoF fleet, compiled: the fleet's set-point map and autopilot
(:mod:`auv_formation_env.core.fleet`, :mod:`auv_formation_env.dynamics.autopilot`), RK4 over the
sub-steps with the quaternion renormalised after each, the bound guard, and the outputs the
physics reads (broadcast position and NED velocity, attitude block), in one call over
``(worlds, vehicles)``. Everything runs in lanes (:data:`~.torpedo.CHUNK` vehicles of one
agent index in consecutive worlds, see :mod:`.torpedo`), each stage one loop over the lanes that
compiles to SIMD, with :mod:`.vmath`'s exp, atan2 and asin; only the gather of the states at the
start and the scatter and bound check at the end go one vehicle at a time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..dynamics.autopilot import INTEGRATORS, SETPOINT
from ..task.observation import ATTITUDE, POSITION_VELOCITY
from . import torpedo_derivative, vmath
from .layouts import digest, guard, source_digest
from .torpedo_derivative import (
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
    N_STATE,
    NMAX,
    OUT,
    RMAX,
    ROWS,
    S_Q,
    S_QW,
    S_QX,
    S_QY,
    S_QZ,
    S_R,
    S_U,
    S_V,
    S_W,
    S_X,
    S_Y,
    S_Z,
    SMAX,
    TDED,
    WAKE,
    X,
    Y,
    at,
    derivative_lanes,
    rotation,
)

#: Rows of the lane scratch beyond the derivative's (:data:`~.torpedo.ROWS`): the action, the
#: integrators before and after, the set-points, and the outputs (position-velocity, attitude).
ACT = ROWS
#: Sizes of those rows' blocks: an action and each of the autopilot's integrator and set-point
#: vectors hold 3 entries (``autopilot.INTEGRATORS``, ``SETPOINT``), the outputs the layouts'.
N_ACTION, N_INTEGRATORS, N_SETPOINT = 3, INTEGRATORS.size, SETPOINT.size
N_PV, N_ATTITUDE = POSITION_VELOCITY.size, ATTITUDE.size
INT = ACT + N_ACTION
NEW_INT = INT + N_INTEGRATORS
SET = NEW_INT + N_INTEGRATORS
PV = SET + N_SETPOINT
ATT = PV + N_PV
STEP_ROWS = ATT + N_ATTITUDE
# _outputs_lanes writes the six and six entries one statement each (so that it vectorises).
assert (N_PV, N_ATTITUDE) == (6, 6), "update _outputs_lanes to the new output layouts"
TWO_PI = 2 * np.pi

#: Action levels, as integers for the kernel.
ACTUATOR, VELOCITY, ACCELERATION = 0, 1, 2
#: Gain vector, in this order (``AutopilotGains`` field names; angles already in radians).
GAINS = ("speed_kp", "speed_ki", "yaw_rate_kp", "yaw_rate_ki", "turning_gain", "nominal_speed",
         "min_schedule_speed", "heave_kp", "heave_ki", "max_pitch", "sin_max_pitch",
         "pitch_kp", "pitch_kd", "heading_kp", "max_yaw_rate")
#: Scenario settings vector: max_speed (m/s), max yaw rate (rad/s), max heave rate (m/s),
#: max acceleration (m/s^2), lead time of the acceleration level (s), dt (s).
SETTINGS = ("max_speed", "max_yaw_rate", "max_heave_rate", "max_acceleration", "lead_time", "dt")
(T_MAX_SPEED, T_MAX_YAW_RATE, T_MAX_HEAVE_RATE, T_MAX_ACCELERATION, T_LEAD_TIME,
 T_DT) = range(len(SETTINGS))
(G_SPEED_KP, G_SPEED_KI, G_YAW_RATE_KP, G_YAW_RATE_KI, G_TURNING_GAIN, G_NOMINAL_SPEED,
 G_MIN_SCHEDULE_SPEED, G_HEAVE_KP, G_HEAVE_KI, G_MAX_PITCH, G_SIN_MAX_PITCH, G_PITCH_KP,
 G_PITCH_KD, G_HEADING_KP, G_MAX_YAW_RATE) = range(len(GAINS))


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
def _wrap(angle):
    """``angle`` into [-pi, pi]: pi - ((pi - angle) mod 2 pi), the mod by floor; the same
    values as ``frames.wrap_angle`` (checked on 5.4 million angles by a review)."""
    y = np.pi - angle
    return np.pi - (y - math.floor(y / TWO_PI) * TWO_PI)


@njit(cache=True, error_model="numpy")
def _setpoints(s, m, level, c, st, g):
    """The action adapter of every lane: the ``ACT`` rows to the set-points (surge speed, yaw
    rate, heave rate) in ``SET``, or, at the actuator level, straight to ``CMD`` with the
    integrators kept."""
    rmax, smax, nmax = c[RMAX], c[SMAX], c[NMAX]
    max_speed, max_yaw_rate, max_heave_rate = st[T_MAX_SPEED], st[T_MAX_YAW_RATE], st[
        T_MAX_HEAVE_RATE]
    reach = st[T_MAX_ACCELERATION]  # max_acceleration ...
    lead = st[T_LEAD_TIME]  # ... times the lead time: the velocity change an action asks for
    heading_kp, max_yaw = g[G_HEADING_KP], g[G_MAX_YAW_RATE]
    if level == ACTUATOR:
        for k in range(m):
            s[at(CMD, k)] = s[at(ACT, k)] * rmax
            s[at(CMD + 1, k)] = s[at(ACT + 1, k)] * smax
            s[at(CMD + 2, k)] = (s[at(ACT + 2, k)] + 1) / 2 * nmax
            for i in range(3):
                s[at(NEW_INT + i, k)] = s[at(INT + i, k)]
    elif level == VELOCITY:
        for k in range(m):
            s[at(SET, k)] = (s[at(ACT, k)] + 1) / 2 * max_speed
            s[at(SET + 1, k)] = s[at(ACT + 1, k)] * max_yaw_rate
            s[at(SET + 2, k)] = s[at(ACT + 2, k)] * max_heave_rate
    else:
        for k in range(m):
            qw, qx = s[at(X + S_QW, k)], s[at(X + S_QX, k)]
            qy, qz = s[at(X + S_QY, k)], s[at(X + S_QZ, k)]
            u, v, w = s[at(X + S_U, k)], s[at(X + S_V, k)], s[at(X + S_W, k)]
            r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
            vn = r11 * u + r12 * v + r13 * w
            ve = r21 * u + r22 * v + r23 * w
            vd = r31 * u + r32 * v + r33 * w
            heading = vmath.atan2(2 * (qx * qy + qz * qw), 1 - 2 * (qy * qy + qz * qz))
            t0 = vn + s[at(ACT, k)] * reach * lead
            t1 = ve + s[at(ACT + 1, k)] * reach * lead
            t2 = vd + s[at(ACT + 2, k)] * reach * lead
            desired = vmath.atan2(t1, t0)
            s[at(SET, k)] = min(math.sqrt(t0 * t0 + t1 * t1), max_speed)
            s[at(SET + 1, k)] = _clip(heading_kp * _wrap(desired - heading), -max_yaw, max_yaw)
            s[at(SET + 2, k)] = _clip(t2, -max_heave_rate, max_heave_rate)


@njit(cache=True, error_model="numpy")
def _autopilot(s, m, c, st, g):
    """The autopilots of every lane (the fleet's ``step`` up to RK4): the ``SET`` rows, state and
    ``INT`` integrators to the actuator command ``CMD`` and the new integrators ``NEW_INT``."""
    rmax, smax, nmax, length = c[RMAX], c[SMAX], c[NMAX], c[LEN]
    # steady_rpm's coefficients, grouped as its products are
    drag_quadratic, d1, decay = c[HRLA] * c[CD0], c[D1], c[DECAY]
    scale = (1 - c[TDED]) * c[KTF]
    kt_term, wake_term, dia = scale * c[KT0], scale * c[KTS] * c[WAKE], c[DIA]
    dt = st[T_DT]
    (speed_kp, speed_ki, yaw_kp, yaw_ki, turning, nominal, min_speed, heave_kp, heave_ki,
     max_pitch, sin_max_pitch, pitch_kp, pitch_kd) = (
        g[G_SPEED_KP], g[G_SPEED_KI], g[G_YAW_RATE_KP], g[G_YAW_RATE_KI], g[G_TURNING_GAIN],
        g[G_NOMINAL_SPEED], g[G_MIN_SCHEDULE_SPEED], g[G_HEAVE_KP], g[G_HEAVE_KI],
        g[G_MAX_PITCH], g[G_SIN_MAX_PITCH], g[G_PITCH_KP], g[G_PITCH_KD])
    for k in range(m):
        qw, qx = s[at(X + S_QW, k)], s[at(X + S_QX, k)]
        qy, qz = s[at(X + S_QY, k)], s[at(X + S_QZ, k)]
        u, v, w = s[at(X + S_U, k)], s[at(X + S_V, k)], s[at(X + S_W, k)]
        q, r = s[at(X + S_Q, k)], s[at(X + S_R, k)]
        u_d, r_d, zdot_d = s[at(SET, k)], s[at(SET + 1, k)], s[at(SET + 2, k)]
        integ0, integ1, integ2 = s[at(INT, k)], s[at(INT + 1, k)], s[at(INT + 2, k)]
        _, _, _, _, _, _, r31, r32, r33 = rotation(qw, qx, qy, qz)
        pitch = -vmath.asin(_clip(2 * (qx * qz - qy * qw), -1.0, 1.0))
        heave = r31 * u + r32 * v + r33 * w
        # Surge speed -> rpm, from steady_rpm (the propeller's rpm holding u_d) plus PI.
        ua = abs(u_d)
        drag = drag_quadratic * ua * ua + d1 * vmath.exp(-decay * ua) * ua
        b = wake_term * ua / dia
        n = (-b + math.sqrt(b * b + 4 * kt_term * drag)) / (2 * kt_term)
        sign = 1.0 if u_d > 0 else (-1.0 if u_d < 0 else 0.0)
        e_speed = u_d - u
        rpm_raw = sign * min(60.0 * n, nmax) + speed_kp * e_speed + speed_ki * integ0
        rpm = _clip(rpm_raw, 0.0, nmax)
        s[at(NEW_INT, k)] = integ0 + (e_speed if rpm_raw == rpm else 0.0) * dt
        # Yaw rate -> rudder, gain-scheduled on speed.
        speed = max(abs(u), min_speed)
        schedule = nominal / speed
        e_yaw = r_d - r
        rudder_raw = r_d * length / (turning * speed) + schedule * (yaw_kp * e_yaw
                                                                    + yaw_ki * integ1)
        rudder = _clip(rudder_raw, -rmax, rmax)
        s[at(NEW_INT + 1, k)] = integ1 + (e_yaw if rudder_raw == rudder else 0.0) * dt
        # Heave rate -> pitch set-point -> stern plane.
        ratio = _clip(zdot_d / speed, -sin_max_pitch, sin_max_pitch)
        e_heave = zdot_d - heave
        theta_raw = -vmath.asin(ratio) - heave_kp * e_heave - heave_ki * integ2
        theta_d = _clip(theta_raw, -max_pitch, max_pitch)
        stern_raw = -pitch_kp * (theta_d - pitch) + pitch_kd * q
        stern = _clip(stern_raw, -smax, smax)
        unsaturated = theta_raw == theta_d and stern_raw == stern
        s[at(NEW_INT + 2, k)] = integ2 + (e_heave if unsaturated else 0.0) * dt
        s[at(CMD, k)], s[at(CMD + 1, k)], s[at(CMD + 2, k)] = rudder, stern, rpm


@njit(cache=True, error_model="numpy", inline="always")
def _copy(s, m, dst, src):
    for i in range(N_STATE):
        for k in range(m):
            s[at(dst + i, k)] = s[at(src + i, k)]


@njit(cache=True, error_model="numpy", inline="always")
def _stage_input(s, m, scale, stage):
    """Y = X + scale * OUT, keeping OUT as RK4 stage ``stage``."""
    for i in range(N_STATE):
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
        for i in range(N_STATE):
            for k in range(m):
                s[at(X + i, k)] = s[at(X + i, k)] + sixth * (
                    s[at(K1 + i, k)] + 2.0 * (s[at(K2 + i, k)] + s[at(K3 + i, k)])
                    + s[at(OUT + i, k)])
        for k in range(m):
            norm = math.sqrt(s[at(X + S_QW, k)] * s[at(X + S_QW, k)]
                             + s[at(X + S_QX, k)] * s[at(X + S_QX, k)]
                             + s[at(X + S_QY, k)] * s[at(X + S_QY, k)]
                             + s[at(X + S_QZ, k)] * s[at(X + S_QZ, k)])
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
        for i in range(N_STATE):
            s[at(X + i, k)] = x[i]
        for i in range(3):
            s[at(INT + i, k)] = x[N_STATE + i]
            s[at(ACT + i, k)] = actions[b0 + k, a, i]
    _setpoints(s, m, level, ca, settings, gains)
    if level != ACTUATOR:
        _autopilot(s, m, ca, settings, gains)
    _advance_lanes(s, m, ca, mrb[a], minv[a], cur[a], settings[T_DT] / substeps, substeps)
    _outputs_lanes(s, m)
    bad = 0
    for k in range(m):
        out = new_state[b0 + k, a]
        ok = True
        for i in range(N_STATE):
            out[i] = s[at(X + i, k)]
            if not abs(out[i]) <= bounds[i]:  # False for NaN and inf too
                ok = False
        if not ok:
            bad += 1
        for i in range(N_INTEGRATORS):
            out[N_STATE + i] = s[at(NEW_INT + i, k)]
        for i in range(N_PV):
            pv[b0 + k, a, i] = s[at(PV + i, k)]
        for i in range(N_ATTITUDE):
            attitude[b0 + k, a, i] = s[at(ATT + i, k)]
    return bad


@njit(cache=True, error_model="numpy")
def step(state, actions, level, c, mrb, minv, cur, gains, settings, substeps, bounds,
         new_state, pv, attitude):
    """Advance ``state`` ``(worlds, vehicles, 19)`` (16 vehicle entries, 3 integrators) by one
    control step into ``new_state``; fill ``pv`` and ``attitude`` ``(worlds, vehicles, 6)``.
    Returns how many vehicles hold a non-finite or out-of-bound entry (0: all well)."""
    s = np.empty(STEP_ROWS * CHUNK)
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
                      np.empty(STEP_ROWS * CHUNK))
    return bad


@njit(cache=True, error_model="numpy", inline="always")
def _output_values(x0, x1, x2, qw, qx, qy, qz, u, v, w, q, r):
    """Position-velocity and attitude of one vehicle: twelve values (``position_velocity``,
    ``attitude``); one formula for the lanes and for :func:`outputs_all`."""
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
    norm = max(math.sqrt(r11 * r11 + r21 * r21), 1e-12)
    return (x0, x1, x2, r11 * u + r12 * v + r13 * w, r21 * u + r22 * v + r23 * w,
            r31 * u + r32 * v + r33 * w, r11 / norm, r21 / norm,
            -vmath.asin(_clip(2 * (qx * qz - qy * qw), -1.0, 1.0)), u, r, q)


@njit(cache=True, error_model="numpy")
def _outputs_lanes(s, m):
    """The outputs of the lanes' ``X`` rows into the ``PV`` and ``ATT`` rows."""
    for k in range(m):
        values = _output_values(
            s[at(X, k)], s[at(X + S_Y, k)], s[at(X + S_Z, k)], s[at(X + S_QW, k)],
            s[at(X + S_QX, k)],
            s[at(X + S_QY, k)], s[at(X + S_QZ, k)], s[at(X + S_U, k)], s[at(X + S_V, k)],
            s[at(X + S_W, k)], s[at(X + S_Q, k)], s[at(X + S_R, k)])
        # The values: the position-velocity, then the attitude, each written by a constant index
        # (a loop over a tuple's entries would not vectorise over the lanes).
        s[at(PV, k)], s[at(PV + 1, k)], s[at(PV + 2, k)] = values[0], values[1], values[2]
        s[at(PV + 3, k)], s[at(PV + 4, k)], s[at(PV + 5, k)] = values[3], values[4], values[5]
        s[at(ATT, k)], s[at(ATT + 1, k)], s[at(ATT + 2, k)] = values[6], values[7], values[8]
        s[at(ATT + 3, k)], s[at(ATT + 4, k)], s[at(ATT + 5, k)] = values[9], values[10], values[11]


@njit(cache=True, error_model="numpy")
def outputs_all(state, pv, attitude):
    """The outputs of ``(worlds, vehicles, >= 16)`` states (after a reset), as the lanes'."""
    for b in range(state.shape[0]):
        for a in range(state.shape[1]):
            x = state[b, a]
            values = _output_values(x[S_X], x[S_Y], x[S_Z], x[S_QW], x[S_QX], x[S_QY], x[S_QZ],
                                    x[S_U], x[S_V], x[S_W], x[S_Q], x[S_R])
            for i in range(N_PV):
                pv[b, a, i] = values[i]
            for i in range(N_ATTITUDE):
                attitude[b, a, i] = values[N_PV + i]


#: The constants the kernels above were compiled with, and the source of the kernels they
#: inline (:func:`.layouts.guard`; numba's cache checks this file alone).
LAYOUT_DIGEST = digest(GAINS, SETTINGS, N_STATE, N_INTEGRATORS, N_SETPOINT, N_PV, N_ATTITUDE,
                       torpedo_derivative.LAYOUT_DIGEST,
                       source_digest(torpedo_derivative, vmath))



guard(LAYOUT_DIGEST, step, step_parallel, outputs_all)
