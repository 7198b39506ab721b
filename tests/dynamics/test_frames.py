"""Rotations: J1 and J2 (the paper's Eq. 8-9, corrected after Fossen 2021) and quaternions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_formation_env.dynamics import frames

angle = st.floats(-np.pi, np.pi, allow_nan=False)
pitch = st.floats(-1.5, 1.5, allow_nan=False)  # away from +-90 deg, where J2 does not exist


def skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


@settings(max_examples=200, deadline=None)
@given(angle, st.floats(-np.pi / 2, np.pi / 2), angle)
def test_j1_is_a_rotation(phi, theta, psi):
    r = frames.euler_to_rotation(phi, theta, psi)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


def test_j1_is_the_zyx_product_of_elementary_rotations(rng):
    # Independent construction: R = Rz(psi) Ry(theta) Rx(phi).
    for phi, theta, psi in rng.uniform(-3, 3, size=(20, 3)):
        rx = np.array([[1, 0, 0], [0, np.cos(phi), -np.sin(phi)], [0, np.sin(phi), np.cos(phi)]])
        ry = np.array([[np.cos(theta), 0, np.sin(theta)], [0, 1, 0],
                       [-np.sin(theta), 0, np.cos(theta)]])
        rz = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
        np.testing.assert_allclose(frames.euler_to_rotation(phi, theta, psi), rz @ ry @ rx,
                                   atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(angle, pitch, angle, st.tuples(*[st.floats(-1, 1)] * 3))
def test_j2_maps_body_rates_to_euler_rates(phi, theta, psi, omega):
    # R_dot = R S(omega) must hold along the Euler-angle path Theta_dot = J2 omega.
    omega = np.array(omega)
    theta_dot = frames.euler_rate_matrix(phi, theta) @ omega
    h = 1e-6
    plus = frames.euler_to_rotation(*(np.array([phi, theta, psi]) + h * theta_dot))
    minus = frames.euler_to_rotation(*(np.array([phi, theta, psi]) - h * theta_dot))
    r_dot = (plus - minus) / (2 * h)
    r = frames.euler_to_rotation(phi, theta, psi)
    np.testing.assert_allclose(r_dot, r @ skew(omega), atol=1e-7)


def test_j2_refuses_the_singular_pitch():
    with pytest.raises(ValueError, match="theta"):
        frames.euler_rate_matrix(0.3, np.pi / 2)


@settings(max_examples=200, deadline=None)
@given(angle, st.floats(-np.pi / 2, np.pi / 2), angle)
def test_quaternion_rotation_matches_euler_rotation(phi, theta, psi):
    q = frames.quaternion_from_euler(phi, theta, psi)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(frames.quaternion_to_rotation(q),
                               frames.euler_to_rotation(phi, theta, psi), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(angle, pitch, angle)
def test_euler_round_trip(phi, theta, psi):
    back = frames.quaternion_to_euler(frames.quaternion_from_euler(phi, theta, psi))
    np.testing.assert_allclose(frames.wrap_angle(np.array(back) - [phi, theta, psi]), 0,
                               atol=1e-9)


def test_quaternion_rate_gives_r_dot_equal_r_skew_omega(rng):
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        omega = rng.normal(size=3)
        h = 1e-6
        q_dot = frames.quaternion_rate(q, omega)
        r_dot = (frames.quaternion_to_rotation(q + h * q_dot)
                 - frames.quaternion_to_rotation(q - h * q_dot)) / (2 * h)
        np.testing.assert_allclose(r_dot, frames.quaternion_to_rotation(q) @ skew(omega),
                                   atol=1e-7)


def test_batched_shapes():
    phi = np.zeros((2, 5))
    assert frames.euler_to_rotation(phi, phi, phi).shape == (2, 5, 3, 3)
    assert frames.quaternion_from_euler(phi, phi, phi).shape == (2, 5, 4)
