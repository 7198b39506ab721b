"""The 6-DoF torpedo model (:mod:`auv_formation_env.dynamics.fossen6dof`) and its autopilots
(:mod:`auv_formation_env.dynamics.autopilot`), compiled: one call advances every vehicle of every
world by one control step (set-point map, autopilot, RK4 sub-steps with the quaternion
renormalised after each, bound guard, broadcast position and velocity, attitude block).

Every formula is the reference's, in its order of operations, so the two agree to rounding: the
transcendental functions come from different libraries (numpy's SIMD loops there, :mod:`.vmath`'s,
within 3 ulp of libm, here); ``hypot`` is ``sqrt(x*x + y*y)`` here (the set-point speed, the
attitude norm: no overflow at these magnitudes); the mass-matrix rows add their zero entries
(:func:`_row`). Coefficients are packed per vehicle into one row of :data:`FIELDS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics.fossen6dof import STATE
from . import vmath
from .layouts import digest, guard, source_digest

#: The 6-DoF state's entries (``dynamics.fossen6dof.STATE``), as offsets within a block of
#: lane rows.
(S_X, S_Y, S_Z, S_QW, S_QX, S_QY, S_QZ, S_U, S_V, S_W, S_P, S_Q, S_R, S_RUDDER, S_STERN,
 S_RPM) = (STATE.index(f) for f in ("x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p",
                                     "q", "r", "rudder", "stern", "rpm"))
N_STATE = STATE.size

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


#: Vehicles are computed in lanes: up to ``CHUNK`` vehicles of one agent index (so one
#: coefficient row) in consecutive worlds, each state entry a row of a scratch vector, so that
#: the derivative's arithmetic is one loop over lanes that LLVM compiles to SIMD instructions
#: (measured: the per-vehicle form, one vehicle at a time, ran scalar). The scratch is one flat
#: array with rows at constant offsets: with separate arrays LLVM cannot rule out that they
#: overlap and gives up on vectorising ("too many memory checks").
CHUNK = 32
#: Rows of the lane scratch (each ``CHUNK`` entries): the state being integrated (16 rows), the
#: stage input, three RK4 stages, the derivative's output, the actuator command, then the
#: derivative's intermediate rows (current in body axes, relative velocity, angle of attack,
#: damping fade, cross-flow forces).
X, Y, K1, K2, K3, OUT = (N_STATE * k for k in range(6))
CMD = 6 * N_STATE
UC, VC, WC, UR, VR, WR, ALPHA, FADE, YCF, NCF, ZCF, MCF = range(CMD + 3, CMD + 15)
ROWS = CMD + 15


@njit(cache=True, error_model="numpy", inline="always")
def at(row, k):
    """Index of lane k of scratch row ``row``."""
    return row * CHUNK + k


@njit(cache=True, error_model="numpy", inline="always")
def _matrix(m):
    """The 36 entries of a (6, 6) matrix, by rows, as scalars (read once, outside the lanes)."""
    return (m[0, 0], m[0, 1], m[0, 2], m[0, 3], m[0, 4], m[0, 5],
            m[1, 0], m[1, 1], m[1, 2], m[1, 3], m[1, 4], m[1, 5],
            m[2, 0], m[2, 1], m[2, 2], m[2, 3], m[2, 4], m[2, 5],
            m[3, 0], m[3, 1], m[3, 2], m[3, 3], m[3, 4], m[3, 5],
            m[4, 0], m[4, 1], m[4, 2], m[4, 3], m[4, 4], m[4, 5],
            m[5, 0], m[5, 1], m[5, 2], m[5, 3], m[5, 4], m[5, 5])


@njit(cache=True, error_model="numpy", inline="always")
def _row(m, i, v):
    """Row i of ``matrix @ v`` in column order, from :func:`_matrix`'s entries. The reference's
    ``_matvec`` skips the zero entries; adding their exact zeros changes no finite result (at
    most the sign of a zero) and needs no branch."""
    b = 6 * i
    return (((((m[b] * v[0] + m[b + 1] * v[1]) + m[b + 2] * v[2]) + m[b + 3] * v[3])
             + m[b + 4] * v[4]) + m[b + 5] * v[5])


@njit(cache=True, error_model="numpy", inline="always")
def _cross_flow_exact(v, r, length):
    """:func:`_cross_flow` without strips and without a branch: both closed forms are computed
    and one is selected, so the lanes vectorise (the one not taken may be inf or NaN)."""
    rh = r * (0.5 * length)
    sa, sb = v + rh, v - rh
    abs_a_a2, abs_b_b2 = abs(sa) * sa * sa, abs(sb) * sb * sb
    dg = (abs_a_a2 - abs_b_b2) / 3.0
    dh = (abs_a_a2 * sa - abs_b_b2 * sb) / 4.0
    wide_f, wide_n = dg / r, (dh - v * dg) / (r * r)
    sgn_l = _sign(v) * length
    thin_f, thin_n = sgn_l * (v * v + rh * rh / 3.0), sgn_l * v * rh * length / 3.0
    wide = abs(rh) > abs(v)
    return (wide_f if wide else thin_f), (wide_n if wide else thin_n)


@njit(cache=True, error_model="numpy")
def derivative_lanes(s, m, c, mrb, minv, cur):
    """The reference's ``derivative`` for the ``m`` lanes of scratch ``s``: reads the rows from
    ``Y`` (state) and ``CMD``, writes the rows from ``OUT``; one coefficient row ``c``,
    matrices (6, 6) and NED current (3,) for every lane. Every loop over lanes compiles to SIMD
    but the strip sums (an inner loop)."""
    cur0, cur1, cur2 = cur[0], cur[1], cur[2]
    has_current = cur0 != 0 or cur1 != 0 or cur2 != 0
    # 1. Current in body axes and the relative velocity.
    for k in range(m):
        u, v, w = s[at(Y + S_U, k)], s[at(Y + S_V, k)], s[at(Y + S_W, k)]
        if has_current:
            r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(
                s[at(Y + S_QW, k)], s[at(Y + S_QX, k)], s[at(Y + S_QY, k)], s[at(Y + S_QZ, k)])
            uc = r11 * cur0 + r21 * cur1 + r31 * cur2
            vvc = r12 * cur0 + r22 * cur1 + r32 * cur2
            wc = r13 * cur0 + r23 * cur1 + r33 * cur2
        else:
            uc = vvc = wc = 0.0
        s[at(UC, k)], s[at(VC, k)], s[at(WC, k)] = uc, vvc, wc
        if has_current:
            u, v, w = u - uc, v - vvc, w - wc
        s[at(UR, k)], s[at(VR, k)], s[at(WR, k)] = u, v, w
    # 2. Angle of attack and the linear damping's fade (:mod:`.vmath`: in SIMD too).
    decay = c[DECAY]
    for k in range(m):
        ur, vr, wr = s[at(UR, k)], s[at(VR, k)], s[at(WR, k)]
        s[at(ALPHA, k)] = vmath.atan2(wr, ur)
        s[at(FADE, k)] = vmath.exp(-decay * math.sqrt(ur * ur + vr * vr + wr * wr))
    # 3. Cross-flow drag (Fossen's strip sums lane by lane, or the closed form in SIMD).
    length = c[LEN]
    if c[STRIPS] != 0:
        for k in range(m):
            y_cf, n_cf = _cross_flow(s[at(VR, k)], s[at(Y + S_R, k)], length, True)
            z_cf, m_cf = _cross_flow(s[at(WR, k)], -s[at(Y + S_Q, k)], length, True)
            s[at(YCF, k)], s[at(NCF, k)], s[at(ZCF, k)], s[at(MCF, k)] = y_cf, n_cf, z_cf, m_cf
    else:
        for k in range(m):
            y_cf, n_cf = _cross_flow_exact(s[at(VR, k)], s[at(Y + S_R, k)], length)
            z_cf, m_cf = _cross_flow_exact(s[at(WR, k)], -s[at(Y + S_Q, k)], length)
            s[at(YCF, k)], s[at(NCF, k)], s[at(ZCF, k)], s[at(MCF, k)] = y_cf, n_cf, z_cf, m_cf
    # 4. Forces, moments and M^-1: every coefficient read once, before the loop.
    rmax, smax, nmax = c[RMAX], c[SMAX], c[NMAX]
    wake, dia, ktf, kt0, kts = c[WAKE], c[DIA], c[KTF], c[KT0], c[KTS]
    kqf, kq0, kqs = c[KQF], c[KQ0], c[KQS]
    cla, cd0, kind, hrla, ccf = c[CLA], c[CD0], c[KIND], c[HRLA], c[CCF]
    rf, sf, rx, sx = c[RF], c[SF], c[RX], c[SX]
    wb = c[W_] - c[B_]
    ax, ay, az = c[AX], c[AY], c[AZ]
    a22, a33, a44, a55, a66 = c[A22], c[A33], c[A44], c[A55], c[A66]
    d1, d2, d3, d4, d5, d6 = c[D1], c[D2], c[D3], c[D4], c[D5], c[D6]
    thrust_share, roll = 1 - c[TDED], c[ROLL]
    rtc, stc, ntc = c[RTC], c[STC], c[NTC]
    mr, mi = _matrix(mrb), _matrix(minv)
    for k in range(m):
        qw, qx = s[at(Y + S_QW, k)], s[at(Y + S_QX, k)]
        qy, qz = s[at(Y + S_QY, k)], s[at(Y + S_QZ, k)]
        u, v, w = s[at(Y + S_U, k)], s[at(Y + S_V, k)], s[at(Y + S_W, k)]
        p, q, r = s[at(Y + S_P, k)], s[at(Y + S_Q, k)], s[at(Y + S_R, k)]
        ur, vr, wr = s[at(UR, k)], s[at(VR, k)], s[at(WR, k)]
        rudder = _clip(s[at(Y + S_RUDDER, k)], -rmax, rmax)
        stern = _clip(s[at(Y + S_STERN, k)], -smax, smax)
        rpm = _clip(s[at(Y + S_RPM, k)], -nmax, nmax)
        rudder_cmd = _clip(s[at(CMD, k)], -rmax, rmax)
        stern_cmd = _clip(s[at(CMD + 1, k)], -smax, smax)
        rpm_cmd = _clip(s[at(CMD + 2, k)], -nmax, nmax)
        # Rotation body -> NED, R(q) (Fossen 2021, Eq. 2.72).
        r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation(qw, qx, qy, qz)
        uc, vvc, wc = s[at(UC, k)], s[at(VC, k)], s[at(WC, k)]
        ncd0, ncd1, ncd2 = r * vvc - q * wc, p * wc - r * uc, q * uc - p * vvc
        speed = math.sqrt(u * u + v * v + w * w)
        rel_speed_sq = ur * ur + vr * vr + wr * wr
        q_v = ur * ur + wr * wr
        q_h = ur * ur + vr * vr
        inv_vertical = 1.0 / math.sqrt(q_v if q_v > 0 else 1.0)
        ca = ur * inv_vertical if q_v > 0 else 1.0
        sa = wr * inv_vertical
        # Propeller.
        n = rpm / 60.0
        abs_n_n = abs(n) * n
        va_term = wake * speed / dia * abs(n) * (1.0 if n > 0 else 0.0)
        thrust = ktf * (kt0 * abs_n_n + kts * va_term)
        torque = kqf * (kq0 * abs_n_n + kqs * va_term)
        # Hull lift and drag.
        cl = cla * s[at(ALPHA, k)]
        cd = cd0 + kind * cl * cl
        dyn = hrla * rel_speed_sq
        drag, lift = dyn * cd, dyn * cl
        x_hull = -ca * drag + sa * lift
        z_hull = -sa * drag - ca * lift
        # Cross-flow drag.
        y_cf, n_cf = -ccf * s[at(YCF, k)], -ccf * s[at(NCF, k)]
        z_cf, m_cf = -ccf * s[at(ZCF, k)], ccf * s[at(MCF, k)]
        # Fins.
        y_rudder = -rf * q_h * rudder
        z_stern = -sf * q_v * stern
        x_fins = -rf * q_h * rudder * rudder - sf * q_v * stern * stern
        # Restoring: net weight along R^T e_z and the moment of (W r_g - B r_b).
        f0, f1, f2 = wb * r31, wb * r32, wb * r33
        m0 = ay * r33 - az * r32
        m1 = az * r31 - ax * r33
        m2 = ax * r32 - ay * r31
        # Coriolis and centripetal (Kirchhoff form) with momentum p = MRB nu_r.
        nu = (ur, vr, wr, p, q, r)
        mom = (_row(mr, 0, nu), _row(mr, 1, nu), _row(mr, 2, nu), _row(mr, 3, nu),
               _row(mr, 4, nu), _row(mr, 5, nu))
        c0 = q * mom[2] - r * mom[1]
        c1 = r * mom[0] - p * mom[2]
        c2 = p * mom[1] - q * mom[0]
        c3 = (vr * mom[2] - wr * mom[1]) + (q * mom[5] - r * mom[4])
        c4 = (wr * mom[0] - ur * mom[2]) + (r * mom[3] - p * mom[5])
        c5 = (ur * mom[1] - vr * mom[0]) + (p * mom[4] - q * mom[3])
        fade = s[at(FADE, k)]
        net = (
            (thrust_share * thrust + x_fins + x_hull) - c0 - 0.0 - d1 * fade * ur + f0,
            (y_rudder + y_cf) - c1 - (-a33 * wr * p) - d2 * fade * vr + f1,
            (z_stern + z_hull + z_cf) - c2 - a22 * vr * p - d3 * wr + f2,
            roll * torque - c3 - ((a33 - a22) * vr * wr + (a66 - a55) * q * r) - d4 * p + m0,
            (-sx * z_stern + m_cf) - c4 - (a44 - a66) * p * r - d5 * q + m1,
            (rx * y_rudder + n_cf) - c5 - (a55 - a44) * p * q - d6 * r + m2,
        )
        s[at(OUT, k)] = r11 * u + r12 * v + r13 * w
        s[at(OUT + S_Y, k)] = r21 * u + r22 * v + r23 * w
        s[at(OUT + S_Z, k)] = r31 * u + r32 * v + r33 * w
        s[at(OUT + S_QW, k)] = 0.5 * (-qx * p - qy * q - qz * r)
        s[at(OUT + S_QX, k)] = 0.5 * (qw * p - qz * q + qy * r)
        s[at(OUT + S_QY, k)] = 0.5 * (qz * p + qw * q - qx * r)
        s[at(OUT + S_QZ, k)] = 0.5 * (-qy * p + qx * q + qw * r)
        s[at(OUT + S_U, k)] = _row(mi, 0, net) + ncd0
        s[at(OUT + S_V, k)] = _row(mi, 1, net) + ncd1
        s[at(OUT + S_W, k)] = _row(mi, 2, net) + ncd2
        s[at(OUT + S_P, k)] = _row(mi, 3, net)
        s[at(OUT + S_Q, k)] = _row(mi, 4, net)
        s[at(OUT + S_R, k)] = _row(mi, 5, net)
        s[at(OUT + S_RUDDER, k)] = (rudder_cmd - rudder) / rtc
        s[at(OUT + S_STERN, k)] = (stern_cmd - stern) / stc
        s[at(OUT + S_RPM, k)] = (rpm_cmd - rpm) / ntc


@njit(cache=True, error_model="numpy")
def derivative(state, command, c, mrb, minv, cur):
    """``(worlds, agents, 16)`` derivatives through :func:`derivative_lanes` (the tests compare
    it with the reference's ``derivative``)."""
    worlds, agents = state.shape[0], state.shape[1]
    out = np.empty((worlds, agents, N_STATE))
    s = np.empty(ROWS * CHUNK)
    for a in range(agents):
        for b0 in range(0, worlds, CHUNK):
            m = min(CHUNK, worlds - b0)
            for k in range(m):
                for i in range(N_STATE):
                    s[at(Y + i, k)] = state[b0 + k, a, i]
                for i in range(3):
                    s[at(CMD + i, k)] = command[b0 + k, a, i]
            derivative_lanes(s, m, c[a], mrb[a], minv[a], cur[a])
            for k in range(m):
                for i in range(N_STATE):
                    out[b0 + k, a, i] = s[at(OUT + i, k)]
    return out


#: The constants the kernels above were compiled with (:func:`.layouts.guard`).
LAYOUT_DIGEST = digest(STATE.fields, FIELDS, source_digest(vmath))



guard(LAYOUT_DIGEST, derivative_lanes, derivative)
