"""The 6-DoF torpedo model (:mod:`auv_formation_env.dynamics.fossen6dof`) and its autopilots
(:mod:`auv_formation_env.dynamics.autopilot`), compiled: one call advances every vehicle of every
world by one control step (set-point map, autopilot, RK4 sub-steps with the quaternion
renormalised after each, bound guard, broadcast position and velocity, attitude block).

Every formula is the reference's, term by term and in its order of operations, so the two agree
to rounding (the transcendental functions come from different libraries: numpy's SIMD loops here
against LLVM's libm calls). Coefficients are packed per vehicle into one row of :data:`FIELDS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Per-vehicle coefficient row: names as in ``Fossen6DofParams`` (arm_* is ``restoring_arm``).
FIELDS = (
    "weight", "buoyancy", "half_rho_lift_area", "zero_lift_drag", "lift_slope",
    "induced_drag_factor", "cross_flow_factor", "hull_length", "crossflow_strips",
    "rudder_factor", "rudder_x", "stern_factor", "stern_x", "rudder_max", "stern_max",
    "rudder_time_constant", "stern_time_constant", "rpm_max", "rpm_time_constant",
    "prop_thrust_factor", "prop_torque_factor", "prop_diameter", "kt0", "kq0", "kt_slope",
    "kq_slope", "wake_factor", "thrust_deduction", "roll_torque_scale", "arm_x", "arm_y", "arm_z",
    "a11", "a22", "a33", "a44", "a55", "a66", "d1", "d2", "d3", "d4", "d5", "d6",
    "linear_damping_decay",
)
(W_, B_, HRLA, CD0, CLA, KIND, CCF, LEN, STRIPS, RF, RX, SF, SX, RMAX, SMAX, RTC, STC, NMAX, NTC,
 KTF, KQF, DIA, KT0, KQ0, KTS, KQS, WAKE, TDED, ROLL, AX, AY, AZ, A11, A22, A33, A44, A55, A66,
 D1, D2, D3, D4, D5, D6, DECAY) = range(len(FIELDS))

_STRIP_NODES = np.linspace(-0.5, 0.5, 21)


def pack(params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(coefficients (agents, F), MRB (agents, 6, 6), M^-1 (agents, 6, 6), current (agents, 3))``
    from a ``Fossen6DofParams``."""
    p = params
    n = p.n_agents
    columns = []
    for name in FIELDS:
        if name.startswith("arm_"):
            value = p.restoring_arm["xyz".index(name[-1])]
        elif name[0] == "a" and name[1:].isdigit():
            value = p.added_mass[:, int(name[1]) - 1]
        elif name[0] == "d" and name[1:].isdigit():
            value = p.linear_damping[:, int(name[1]) - 1]
        else:
            value = getattr(p, name)
        columns.append(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
    coefficients = np.ascontiguousarray(np.stack(columns, axis=1))
    mrb = np.ascontiguousarray(np.moveaxis(p.rigid_body_mass, -1, 0))
    minv = np.ascontiguousarray(np.moveaxis(p.mass_matrix_inverse, -1, 0))
    current = np.ascontiguousarray(np.broadcast_to(np.asarray(p.current, float), (n, 3)))
    return coefficients, mrb, minv, current


@njit(cache=True, error_model="numpy", inline="always")
def _clip(x, low, high):
    return min(max(x, low), high)


@njit(cache=True, error_model="numpy", inline="always")
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@njit(cache=True, error_model="numpy", inline="always")
def _cross_flow(v, r, length, strips):
    """(F, N) of :func:`~auv_formation_env.dynamics.cross_flow.cross_flow` for one vehicle."""
    if strips:
        dx = length * (1.0 / 20.0)
        f_sum = 0.0
        n_sum = 0.0
        for k in range(21):
            x = length * _STRIP_NODES[k]
            s = v + x * r
            f = abs(s) * s
            f_sum += f
            n_sum += x * f
        return dx * f_sum, dx * n_sum
    rh = r * (0.5 * length)
    if abs(rh) > abs(v):
        sa, sb = v + rh, v - rh
        abs_a_a2, abs_b_b2 = abs(sa) * sa * sa, abs(sb) * sb * sb
        dg = (abs_a_a2 - abs_b_b2) / 3.0
        dh = (abs_a_a2 * sa - abs_b_b2 * sb) / 4.0
        return dg / r, (dh - v * dg) / (r * r)
    sgn_l = _sign(v) * length
    return sgn_l * (v * v + rh * rh / 3.0), sgn_l * v * rh * length / 3.0


@njit(cache=True, error_model="numpy", inline="always")
def rotation(qw, qx, qy, qz):
    """R(q), body -> NED, of a unit quaternion (Fossen 2021, Eq. 2.72): nine entries, by rows."""
    return (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw),
            2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw),
            2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy))


@njit(cache=True, error_model="numpy", inline="always")
def _row(matrix, i, vector):
    """Row i of ``matrix @ vector`` in column order. The reference's ``_matvec`` skips the zero
    entries; adding their exact zeros changes no finite result (at most the sign of a zero) and
    is 8 % faster measured A/B, as it needs no branch."""
    return (((((matrix[i, 0] * vector[0] + matrix[i, 1] * vector[1]) + matrix[i, 2] * vector[2])
              + matrix[i, 3] * vector[3]) + matrix[i, 4] * vector[4]) + matrix[i, 5] * vector[5])


@njit(cache=True, error_model="numpy", inline="always")
def derivative_one(x, cmd, c, mrb, minv, cur, out):
    """The reference's ``derivative`` for one vehicle: state ``x`` (16,), command (3,), its
    coefficient row ``c``, matrices (6, 6) and NED current (3,); writes ``out`` (16,)."""
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    u, v, w, p, q, r = x[7], x[8], x[9], x[10], x[11], x[12]
    rudder = _clip(x[13], -c[RMAX], c[RMAX])
    stern = _clip(x[14], -c[SMAX], c[SMAX])
    rpm = _clip(x[15], -c[NMAX], c[NMAX])
    rudder_cmd = _clip(cmd[0], -c[RMAX], c[RMAX])
    stern_cmd = _clip(cmd[1], -c[SMAX], c[SMAX])
    rpm_cmd = _clip(cmd[2], -c[NMAX], c[NMAX])
    # Rotation body -> NED, R(q) (Fossen 2021, Eq. 2.72).
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
    if cur[0] != 0 or cur[1] != 0 or cur[2] != 0:
        uc = r11 * cur[0] + r21 * cur[1] + r31 * cur[2]
        vvc = r12 * cur[0] + r22 * cur[1] + r32 * cur[2]
        wc = r13 * cur[0] + r23 * cur[1] + r33 * cur[2]
        ncd0, ncd1, ncd2 = r * vvc - q * wc, p * wc - r * uc, q * uc - p * vvc
        ur, vr, wr = u - uc, v - vvc, w - wc
    else:
        ncd0 = ncd1 = ncd2 = 0.0
        ur, vr, wr = u, v, w
    speed = math.sqrt(u * u + v * v + w * w)
    rel_speed_sq = ur * ur + vr * vr + wr * wr
    alpha = math.atan2(wr, ur)
    q_v = ur * ur + wr * wr
    q_h = ur * ur + vr * vr
    inv_vertical = 1.0 / math.sqrt(q_v if q_v > 0 else 1.0)
    ca = ur * inv_vertical if q_v > 0 else 1.0
    sa = wr * inv_vertical
    # Propeller.
    n = rpm / 60.0
    abs_n_n = abs(n) * n
    va_term = c[WAKE] * speed / c[DIA] * abs(n) * (1.0 if n > 0 else 0.0)
    thrust = c[KTF] * (c[KT0] * abs_n_n + c[KTS] * va_term)
    torque = c[KQF] * (c[KQ0] * abs_n_n + c[KQS] * va_term)
    # Hull lift and drag.
    cl = c[CLA] * alpha
    cd = c[CD0] + c[KIND] * cl * cl
    dyn = c[HRLA] * rel_speed_sq
    drag, lift = dyn * cd, dyn * cl
    x_hull = -ca * drag + sa * lift
    z_hull = -sa * drag - ca * lift
    # Cross-flow drag.
    strips = c[STRIPS] != 0
    y_cf, n_cf = _cross_flow(vr, r, c[LEN], strips)
    z_cf, m_cf = _cross_flow(wr, -q, c[LEN], strips)
    y_cf, n_cf = -c[CCF] * y_cf, -c[CCF] * n_cf
    z_cf, m_cf = -c[CCF] * z_cf, c[CCF] * m_cf
    # Fins.
    y_rudder = -c[RF] * q_h * rudder
    z_stern = -c[SF] * q_v * stern
    x_fins = -c[RF] * q_h * rudder * rudder - c[SF] * q_v * stern * stern
    # Restoring: net weight along R^T e_z and the moment of (W r_g - B r_b).
    wb = c[W_] - c[B_]
    f0, f1, f2 = wb * r31, wb * r32, wb * r33
    m0 = c[AY] * r33 - c[AZ] * r32
    m1 = c[AZ] * r31 - c[AX] * r33
    m2 = c[AX] * r32 - c[AY] * r31
    # Coriolis and centripetal (Kirchhoff form) with momentum p = MRB nu_r.
    nu = (ur, vr, wr, p, q, r)
    mom = (_row(mrb, 0, nu), _row(mrb, 1, nu), _row(mrb, 2, nu), _row(mrb, 3, nu),
           _row(mrb, 4, nu), _row(mrb, 5, nu))
    c0 = q * mom[2] - r * mom[1]
    c1 = r * mom[0] - p * mom[2]
    c2 = p * mom[1] - q * mom[0]
    c3 = (vr * mom[2] - wr * mom[1]) + (q * mom[5] - r * mom[4])
    c4 = (wr * mom[0] - ur * mom[2]) + (r * mom[3] - p * mom[5])
    c5 = (ur * mom[1] - vr * mom[0]) + (p * mom[4] - q * mom[3])
    a22, a33, a44, a55, a66 = c[A22], c[A33], c[A44], c[A55], c[A66]
    fade = math.exp(-c[DECAY] * math.sqrt(rel_speed_sq))
    net = (
        ((1 - c[TDED]) * thrust + x_fins + x_hull) - c0 - 0.0 - c[D1] * fade * ur + f0,
        (y_rudder + y_cf) - c1 - (-a33 * wr * p) - c[D2] * fade * vr + f1,
        (z_stern + z_hull + z_cf) - c2 - a22 * vr * p - c[D3] * wr + f2,
        c[ROLL] * torque - c3 - ((a33 - a22) * vr * wr + (a66 - a55) * q * r) - c[D4] * p + m0,
        (-c[SX] * z_stern + m_cf) - c4 - (a44 - a66) * p * r - c[D5] * q + m1,
        (c[RX] * y_rudder + n_cf) - c5 - (a55 - a44) * p * q - c[D6] * r + m2,
    )
    mom = (_row(minv, 0, net), _row(minv, 1, net), _row(minv, 2, net), _row(minv, 3, net),
           _row(minv, 4, net), _row(minv, 5, net))
    out[0] = r11 * u + r12 * v + r13 * w
    out[1] = r21 * u + r22 * v + r23 * w
    out[2] = r31 * u + r32 * v + r33 * w
    out[3] = 0.5 * (-qx * p - qy * q - qz * r)
    out[4] = 0.5 * (qw * p - qz * q + qy * r)
    out[5] = 0.5 * (qz * p + qw * q - qx * r)
    out[6] = 0.5 * (-qy * p + qx * q + qw * r)
    out[7] = mom[0] + ncd0
    out[8] = mom[1] + ncd1
    out[9] = mom[2] + ncd2
    out[10] = mom[3]
    out[11] = mom[4]
    out[12] = mom[5]
    out[13] = (rudder_cmd - rudder) / c[RTC]
    out[14] = (stern_cmd - stern) / c[STC]
    out[15] = (rpm_cmd - rpm) / c[NTC]


@njit(cache=True, error_model="numpy")
def derivative(state, command, c, mrb, minv, cur):
    """``(worlds, agents, 16)`` derivatives; the reference's ``derivative`` (tests compare)."""
    worlds, agents = state.shape[0], state.shape[1]
    out = np.empty((worlds, agents, 16))
    for b in range(worlds):
        for a in range(agents):
            derivative_one(state[b, a], command[b, a], c[a], mrb[a], minv[a], cur[a], out[b, a])
    return out
