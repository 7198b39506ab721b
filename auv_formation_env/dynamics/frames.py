"""Rotations between the body frame and the NED frame, batched over leading axes.

Conventions (Fossen 2021, Ch. 2; SNAME 1950):
- NED: x north, y east, z down. Body: x forward, y starboard, z down.
- Euler angles (phi, theta, psi) are roll, pitch, yaw, zyx order: R = Rz(psi) Ry(theta) Rx(phi).
- Unit quaternions are scalar first, q = (eta, eps1, eps2, eps3).

The paper prints J1 and J2 (its Eq. 8-9) with typos (see PAPER-NOTES.md); the matrices here follow
Fossen's handbook (Eq. 2.18 and 2.28 of the 2nd edition), and the tests check them independently.
All functions accept arrays with any leading shape ``(...,)`` and never modify their inputs.
"""

from __future__ import annotations

import numpy as np

from ..validation import InputError

#: Below this |cos(theta)| the Euler-rate matrix J2 is refused (pitch within ~1e-7 deg of +-90 deg).
GIMBAL_LOCK_COS_TOL = 1e-9


def euler_to_rotation(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """J1(Theta): body-to-NED rotation matrix, shape ``(..., 3, 3)``."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    rows = (
        (cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
        (spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
        (-sth, cth * sphi, cth * cphi),
    )
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def euler_rate_matrix(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """J2(Theta): maps body angular rates (p, q, r) to Euler-angle rates, shape ``(..., 3, 3)``.

    J2 is singular at theta = +-90 deg. Rather than return inf, this raises ``ValueError`` there;
    the 6-DoF model integrates a unit quaternion instead, so it never needs J2.
    """
    cth = np.cos(theta)
    if np.any(np.abs(cth) < GIMBAL_LOCK_COS_TOL):
        raise InputError(
            "theta: Euler-rate matrix J2 is singular at pitch +-90 deg (|cos(theta)| < "
            f"{GIMBAL_LOCK_COS_TOL}); use the quaternion kinematics instead"
        )
    cphi, sphi = np.cos(phi), np.sin(phi)
    tth = np.tan(theta)
    zero, one = np.zeros_like(cphi * cth), np.ones_like(cphi * cth)
    rows = (
        (one, sphi * tth, cphi * tth),
        (zero, cphi, -sphi),
        (zero, sphi / cth, cphi / cth),
    )
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def quaternion_from_euler(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Unit quaternion (scalar first) of the zyx Euler angles, shape ``(..., 4)``."""
    cr, sr = np.cos(np.asarray(phi) / 2), np.sin(np.asarray(phi) / 2)
    cp, sp = np.cos(np.asarray(theta) / 2), np.sin(np.asarray(theta) / 2)
    cy, sy = np.cos(np.asarray(psi) / 2), np.sin(np.asarray(psi) / 2)
    q = (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
    return np.stack(np.broadcast_arrays(*q), axis=-1)


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """R(q) = I + 2 eta S(eps) + 2 S(eps)^2 for a unit quaternion, shape ``(..., 3, 3)``."""
    w, x, y, z = (q[..., k] for k in range(4))
    rows = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def quaternion_pitch(q: np.ndarray) -> np.ndarray:
    """Pitch theta of a unit quaternion, in [-90, 90] deg (theta = -asin(R31))."""
    return -np.arcsin(np.clip(2 * (q[..., 1] * q[..., 3] - q[..., 2] * q[..., 0]), -1.0, 1.0))


def quaternion_heading(q: np.ndarray) -> np.ndarray:
    """Yaw psi of a unit quaternion, in (-pi, pi]."""
    w, x, y, z = (q[..., k] for k in range(4))
    return np.arctan2(2 * (x * y + z * w), 1 - 2 * (y * y + z * z))


def quaternion_to_euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Euler angles (phi, theta, psi) of a unit quaternion; theta is clipped to [-90, 90] deg."""
    w, x, y, z = (q[..., k] for k in range(4))
    phi = np.arctan2(2 * (y * z + x * w), 1 - 2 * (x * x + y * y))
    theta = quaternion_pitch(q)
    psi = quaternion_heading(q)
    return phi, theta, psi


def quaternion_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """q_dot = 1/2 T(q) omega (Fossen 2021, Eq. 2.40) for body rates omega = (p, q, r)."""
    w, x, y, z = (q[..., k] for k in range(4))
    p, qq, r = (omega[..., k] for k in range(3))
    return 0.5 * np.stack(
        (
            -x * p - y * qq - z * r,
            w * p - z * qq + y * r,
            z * p + w * qq - x * r,
            -y * p + x * qq + w * r,
        ),
        axis=-1,
    )


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Smallest signed angle, in (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle), 2 * np.pi)
