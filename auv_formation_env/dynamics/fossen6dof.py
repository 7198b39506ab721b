"""Fossen's 6-DoF model of a torpedo-shaped AUV (the paper's Eq. 4 and 8-10), batched.

    eta_dot = J(eta) nu,    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

with the REMUS 100 formulation of Fossen (2021), §8.4.2. Relative velocity nu_r = nu - nu_c for a
constant, irrotational ocean current given in NED (Fossen 2021, §10.3).

State, 16 entries (see :data:`STATE`): NED position (m, z down); attitude as a unit quaternion
(scalar first), so pitch +-90 deg is no singularity; body velocities (u, v, w) (m/s) and rates
(p, q, r) (rad/s); actual rudder and stern-plane angles (rad) and shaft speed (rpm).
Command, 3 entries: commanded rudder and stern-plane angles (rad) and shaft speed (rpm); each is
saturated at the vehicle's limits, then followed through a first-order lag.

Forces included: rigid-body and added-mass inertia and Coriolis (with the Munk-moment entries of
C_A removed, as the handbook does since no quadratic rotational damping balances them); linear
damping (surge and sway fading with speed); hull lift and drag as a low-aspect wing in the
vertical plane; cross-flow drag by strip theory in both the horizontal and the vertical plane
(the handbook's file integrates the horizontal plane only; the hull is a body of revolution, so
this model integrates both), exactly or, per vehicle (``TorpedoSpec.crossflow = "strips"``), by
the file's 21-node sum; rudder and stern-plane lift and induced drag; propeller thrust and
torque from shaft speed and advance number; restoring forces of weight and buoyancy. The current
is a full 3-D NED vector, rotated into body axes by the whole attitude (the file's is horizontal
and rotated by the heading alone).

Simplifications shared with the file: the propeller's advance speed comes from the ground speed,
not the speed through the water (wrong in a current); fin lift ignores the local flow angle at
the fin (v + x r); the Munk moments of C_A are removed.

Sign conventions (Fossen 2021): positive rudder gives a positive yaw rate; positive stern plane
pitches the nose down (so a vehicle under way dives).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .cross_flow import cross_flow
from .fossen6dof_params import Fossen6DofParams
from .frames import quaternion_from_euler, quaternion_to_euler
from .integrate import POSITION_BOUND, RATE_BOUND, SPEED_BOUND
from .layout import Layout

STATE = Layout(
    fields=(
        "x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r",
        "rudder", "stern", "rpm",
    ),
    groups={
        "position": ("x", "y", "z"),
        "quaternion": ("qw", "qx", "qy", "qz"),
        "linear_velocity": ("u", "v", "w"),
        "angular_velocity": ("p", "q", "r"),
        "nu": ("u", "v", "w", "p", "q", "r"),
        "actuators": ("rudder", "stern", "rpm"),
    },
    units={
        "x": "m", "y": "m", "z": "m", "qw": "-", "qx": "-", "qy": "-", "qz": "-",
        "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
        "rudder": "rad", "stern": "rad", "rpm": "rpm",
    },
)
COMMAND = Layout(
    fields=("rudder", "stern", "rpm"), units={"rudder": "rad", "stern": "rad", "rpm": "rpm"}
)
_QUAT = STATE.slice("quaternion")
#: Physical bounds on |state| for the integrator's guard (see :mod:`.integrate`): positions,
#: a unit quaternion (1 + slack), speeds, rates, fin angles (rad) and 1e5 rpm.
BOUNDS = np.array([POSITION_BOUND] * 3 + [1.5] * 4 + [SPEED_BOUND] * 3 + [RATE_BOUND] * 3
                  + [np.pi, np.pi, 1.0e5])
(_X, _Y, _Z, _QW, _QX, _QY, _QZ, _U, _V, _W, _P, _Q, _R, _RUDDER, _STERN, _RPM) = (
    STATE.index(name) for name in STATE.fields
)


def _matvec(
    matrices: np.ndarray, nonzero: tuple[tuple[int, int], ...], vector: Sequence, rows: range
) -> list:
    """Rows ``rows`` of M v per agent, summing only the entries in ``nonzero``."""
    out: list = [0.0 for _ in rows]
    for i, j in nonzero:
        if i in rows:
            out[i - rows.start] = out[i - rows.start] + matrices[i, j] * vector[j]
    return out


def _cross(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def derivative(state: np.ndarray, command: np.ndarray, params: Fossen6DofParams) -> np.ndarray:
    """State derivative ``(..., agents, 16)`` of the 6-DoF model; pure, no input is modified."""
    s = np.ascontiguousarray(np.moveaxis(state, -1, 0))
    qw, qx, qy, qz = s[_QW], s[_QX], s[_QY], s[_QZ]
    u, v, w, p, q, r = s[_U], s[_V], s[_W], s[_P], s[_Q], s[_R]
    p_ = params
    rudder = np.minimum(np.maximum(s[_RUDDER], -p_.rudder_max), p_.rudder_max)
    stern = np.minimum(np.maximum(s[_STERN], -p_.stern_max), p_.stern_max)
    rpm = np.minimum(np.maximum(s[_RPM], -p_.rpm_max), p_.rpm_max)
    cmd = np.moveaxis(command, -1, 0)
    rudder_cmd = np.minimum(np.maximum(cmd[0], -p_.rudder_max), p_.rudder_max)
    stern_cmd = np.minimum(np.maximum(cmd[1], -p_.stern_max), p_.stern_max)
    rpm_cmd = np.minimum(np.maximum(cmd[2], -p_.rpm_max), p_.rpm_max)

    # Rotation body -> NED, R(q) (Fossen 2021, Eq. 2.72).
    r11 = 1 - 2 * (qy * qy + qz * qz)
    r12 = 2 * (qx * qy - qz * qw)
    r13 = 2 * (qx * qz + qy * qw)
    r21 = 2 * (qx * qy + qz * qw)
    r22 = 1 - 2 * (qx * qx + qz * qz)
    r23 = 2 * (qy * qz - qx * qw)
    r31 = 2 * (qx * qz - qy * qw)
    r32 = 2 * (qy * qz + qx * qw)
    r33 = 1 - 2 * (qx * qx + qy * qy)

    # Current in body axes, nu_c = R^T v_c, and its body-frame rate -omega x nu_c.
    if p_.has_current:
        vc = np.moveaxis(np.broadcast_to(p_.current, (*state.shape[:-1], 3)), -1, 0)
        uc = r11 * vc[0] + r21 * vc[1] + r31 * vc[2]
        vvc = r12 * vc[0] + r22 * vc[1] + r32 * vc[2]
        wc = r13 * vc[0] + r23 * vc[1] + r33 * vc[2]
        nu_c_dot = (r * vvc - q * wc, p * wc - r * uc, q * uc - p * vvc)
        ur, vr, wr = u - uc, v - vvc, w - wc
    else:
        nu_c_dot = (0.0, 0.0, 0.0)
        ur, vr, wr = u, v, w

    speed = np.sqrt(u * u + v * v + w * w)
    rel_speed_sq = ur * ur + vr * vr + wr * wr
    alpha = np.arctan2(wr, ur)
    q_v = ur * ur + wr * wr  # squared speed in the vertical plane
    q_h = ur * ur + vr * vr
    inv_vertical = 1.0 / np.sqrt(np.where(q_v > 0, q_v, 1.0))
    ca = np.where(q_v > 0, ur * inv_vertical, 1.0)  # cos(alpha), sin(alpha) without trig
    sa = wr * inv_vertical

    # Propeller (Fossen 2021, §8.4.2): KT, KQ linear in J = Va / (n D) for forward thrust.
    n = rpm / 60.0
    abs_n_n = np.abs(n) * n
    forward = n > 0
    va_term = p_.wake_factor * speed / p_.prop_diameter * np.abs(n) * forward
    thrust = p_.prop_thrust_factor * (p_.kt0 * abs_n_n + p_.kt_slope * va_term)
    torque = p_.prop_torque_factor * (p_.kq0 * abs_n_n + p_.kq_slope * va_term)

    # Hull as a low-aspect-ratio wing in the vertical plane (Beard & McLain 2012; Fossen 2021).
    cl = p_.lift_slope * alpha
    cd = p_.zero_lift_drag + p_.induced_drag_factor * cl * cl
    dyn = p_.half_rho_lift_area * rel_speed_sq
    drag, lift = dyn * cd, dyn * cl
    x_hull = -ca * drag + sa * lift
    z_hull = -sa * drag - ca * lift

    # Cross-flow drag by strip theory, horizontal and vertical planes, integrated in closed form
    # (or summed over Fossen's 21 strips, the vehicle's ``crossflow`` choice).
    y_cf, n_cf = cross_flow(vr, r, p_)
    z_cf, m_cf = cross_flow(wr, -q, p_)
    y_cf, n_cf = -p_.cross_flow_factor * y_cf, -p_.cross_flow_factor * n_cf
    z_cf, m_cf = -p_.cross_flow_factor * z_cf, p_.cross_flow_factor * m_cf

    # Fins: lift proportional to deflection, induced drag to its square (Fossen 2021, §8.4.2).
    y_rudder = -p_.rudder_factor * q_h * rudder
    z_stern = -p_.stern_factor * q_v * stern
    x_fins = -p_.rudder_factor * q_h * rudder * rudder - p_.stern_factor * q_v * stern * stern

    # Restoring forces: weight down and buoyancy up in NED, expressed in body axes.
    ez = (r31, r32, r33)  # R^T e_z
    f_net = tuple((p_.weight - p_.buoyancy) * e for e in ez)
    restoring_moment = _cross(p_.restoring_arm, ez)  # (W r_g - B r_b) x R^T e_z

    # Coriolis and centripetal: C(nu) nu = [w x p1 ; v x p1 + w x p2] with p = M nu (Kirchhoff).
    nu_r = (ur, vr, wr, p, q, r)
    momentum = _matvec(p_.rigid_body_mass, p_.rigid_body_mass_nonzero, nu_r, range(6))
    p1, p2 = tuple(momentum[0:3]), tuple(momentum[3:6])
    lin, ang = (ur, vr, wr), (p, q, r)
    c_rb1 = _cross(ang, p1)
    c_rb2 = tuple(a + b for a, b in zip(_cross(lin, p1), _cross(ang, p2), strict=True))
    _a11, a22, a33, a44, a55, a66 = (p_.added_mass[..., k] for k in range(6))
    # C_A nu_r for a diagonal M_A, Munk-moment entries removed (Fossen's remus100 file).
    c_a = (
        0.0,
        -a33 * wr * p,
        a22 * vr * p,
        (a33 - a22) * vr * wr + (a66 - a55) * q * r,
        (a44 - a66) * p * r,
        (a55 - a44) * p * q,
    )

    fade = np.exp(-p_.linear_damping_decay * np.sqrt(rel_speed_sq))
    d = p_.linear_damping
    damping = (
        d[..., 0] * fade * ur, d[..., 1] * fade * vr, d[..., 2] * wr,
        d[..., 3] * p, d[..., 4] * q, d[..., 5] * r,
    )

    tau = (
        (1 - p_.thrust_deduction) * thrust + x_fins + x_hull,
        y_rudder + y_cf,
        z_stern + z_hull + z_cf,
        p_.roll_torque_scale * torque,
        -p_.stern_x * z_stern + m_cf,
        p_.rudder_x * y_rudder + n_cf,
    )
    coriolis = (*c_rb1, *c_rb2)
    restoring = (*f_net, *restoring_moment)
    net = [
        tau[k] - coriolis[k] - c_a[k] - damping[k] + restoring[k] for k in range(6)
    ]
    nu_r_dot = _matvec(
        p_.mass_matrix_inverse, p_.mass_matrix_inverse_nonzero, net, range(6)
    )

    out = np.empty((STATE.size, *np.broadcast_shapes(state.shape[:-1], command.shape[:-1])))
    out[_X] = r11 * u + r12 * v + r13 * w
    out[_Y] = r21 * u + r22 * v + r23 * w
    out[_Z] = r31 * u + r32 * v + r33 * w
    out[_QW] = 0.5 * (-qx * p - qy * q - qz * r)
    out[_QX] = 0.5 * (qw * p - qz * q + qy * r)
    out[_QY] = 0.5 * (qz * p + qw * q - qx * r)
    out[_QZ] = 0.5 * (-qy * p + qx * q + qw * r)
    out[_U] = nu_r_dot[0] + nu_c_dot[0]
    out[_V] = nu_r_dot[1] + nu_c_dot[1]
    out[_W] = nu_r_dot[2] + nu_c_dot[2]
    out[_P] = nu_r_dot[3]
    out[_Q] = nu_r_dot[4]
    out[_R] = nu_r_dot[5]
    out[_RUDDER] = (rudder_cmd - rudder) / p_.rudder_time_constant
    out[_STERN] = (stern_cmd - stern) / p_.stern_time_constant
    out[_RPM] = (rpm_cmd - rpm) / p_.rpm_time_constant
    return np.moveaxis(out, 0, -1)


def normalise(state: np.ndarray) -> np.ndarray:
    """Projection for the integrator: rescale the quaternion to unit length (a new array)."""
    out = state.copy(order="K")  # keeps the component-major layout, see derivative()
    quat = out[..., _QUAT]
    out[..., _QUAT] = quat / np.sqrt(np.sum(quat * quat, axis=-1, keepdims=True))
    return out


def initial_state(
    shape: tuple[int, ...],
    position: np.ndarray | Sequence[float] = (0.0, 0.0, 0.0),
    euler: np.ndarray | Sequence[float] = (0.0, 0.0, 0.0),
    surge: np.ndarray | float = 0.0,
    rpm: np.ndarray | float = 0.0,
) -> np.ndarray:
    """A state array ``(*shape, 16)`` at the given position, attitude (rad) and surge speed."""
    out = STATE.zeros(shape)
    out[..., STATE.slice("position")] = position
    euler = np.asarray(euler, dtype=float)
    out[..., _QUAT] = quaternion_from_euler(euler[..., 0], euler[..., 1], euler[..., 2])
    out[..., STATE.index("u")] = surge
    out[..., STATE.index("rpm")] = rpm
    return component_major(out)


def component_major(state: np.ndarray) -> np.ndarray:
    """The same values ``(..., 16)``, stored component by component (a view of a ``(16, ...)``
    buffer). The model computes per component, so in this layout it copies nothing, and RK4's
    array sums on it run over contiguous memory; any layout is accepted and gives equal results.
    """
    return np.moveaxis(np.ascontiguousarray(np.moveaxis(state, -1, 0)), 0, -1)


def euler_angles(state: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of each vehicle, ``(..., 3)``."""
    return np.stack(quaternion_to_euler(state[..., _QUAT]), axis=-1)
