"""The paper's kinematic model (Eq. 11) and its feedback linearisation (Eq. 12-14)."""

import numpy as np
import pytest

from auv_formation_env.dynamics import double_integrator, kinematic
from auv_formation_env.dynamics.integrate import rk4_step

from conftest import read_only

S = kinematic.STATE


def make_state(n=1, **values):
    state = S.zeros((1, n))
    for name, value in values.items():
        state[..., S.index(name)] = value
    return state


def run(state, command, params, duration, dt=0.01):
    for _ in range(round(duration / dt)):
        state = rk4_step(kinematic.derivative, state, command, params, dt)
    return state


def test_speed_lag_and_straight_line_match_the_closed_form():
    lam, v_start, v_cmd, psi, t = 2.0, 1.0, 3.0, 0.7, 5.0
    params = kinematic.KinematicParams.uniform(1, lambda_v=lam)
    end = run(make_state(v=v_start, psi=psi), np.array([[[v_cmd, 0.0, 0.0]]]), params, t)
    v_exact = v_cmd + (v_start - v_cmd) * np.exp(-t / lam)
    distance = v_cmd * t + (v_start - v_cmd) * lam * (1 - np.exp(-t / lam))
    assert end[0, 0, S.index("v")] == pytest.approx(v_exact, abs=1e-9)
    assert end[0, 0, S.index("x")] == pytest.approx(distance * np.cos(psi), abs=1e-8)
    assert end[0, 0, S.index("y")] == pytest.approx(distance * np.sin(psi), abs=1e-8)


def test_yaw_rate_and_heave_lags_match_the_closed_form():
    lam_r, lam_z, r0, vz0, t = 0.5, 1.5, 0.2, -0.4, 4.0
    params = kinematic.KinematicParams.uniform(1, lambda_r=lam_r, lambda_z=lam_z)
    end = run(make_state(), np.array([[[0.0, r0, vz0]]]), params, t)
    assert end[0, 0, S.index("r")] == pytest.approx(r0 * (1 - np.exp(-t / lam_r)), abs=1e-9)
    psi = r0 * (t - lam_r * (1 - np.exp(-t / lam_r)))
    assert end[0, 0, S.index("psi")] == pytest.approx(psi, abs=1e-9)
    z = vz0 * (t - lam_z * (1 - np.exp(-t / lam_z)))
    assert end[0, 0, S.index("z")] == pytest.approx(z, abs=1e-9)


def test_constant_speed_and_turn_rate_give_a_circle():
    v, w, psi0, t = 2.0, 0.3, 0.4, 7.0
    params = kinematic.KinematicParams.uniform(1)
    end = run(make_state(v=v, r=w, psi=psi0), np.array([[[v, w, 0.0]]]), params, t)
    assert end[0, 0, S.index("x")] == pytest.approx(v / w * (np.sin(psi0 + w * t)
                                                             - np.sin(psi0)), abs=1e-8)
    assert end[0, 0, S.index("y")] == pytest.approx(-v / w * (np.cos(psi0 + w * t)
                                                              - np.cos(psi0)), abs=1e-8)


def test_feedback_linearised_hand_point_is_a_double_integrator(rng):
    """Eq. 13-14 turn Eq. 11 into Eq. 15: the hand point must follow the double integrator."""
    n, dt, steps = 4, 0.1, 200
    params = kinematic.KinematicParams(
        lambda_v=np.array([0.5, 1.0, 2.0, 1.5]), lambda_r=np.array([0.3, 0.5, 0.8, 1.0]),
        lambda_z=np.array([1.0, 0.7, 1.2, 2.0]), hand_distance=np.array([0.3, 0.5, 1.0, 2.0]),
    )
    state = make_state(n, v=5.0, psi=rng.uniform(-np.pi, np.pi, size=(1, n)))
    reference = kinematic.hand_point(state, params)
    errors = []
    for k in range(steps):
        u = 0.5 * np.stack([np.sin(0.05 * k + np.arange(n)), np.cos(0.03 * k * np.arange(1, n + 1)),
                            0.2 * np.sin(0.02 * k) * np.ones(n)], axis=-1)[None]
        state = rk4_step(kinematic.hand_point_derivative, state, u, params, dt, substeps=10)
        reference = double_integrator.exact_step(reference, u, dt)
        errors.append(np.max(np.abs(kinematic.hand_point(state, params) - reference)))
    assert max(errors) < 1e-6, max(errors)


def test_batched_equals_separate(rng):
    n = 5
    params = kinematic.KinematicParams(*(rng.uniform(0.3, 2.0, size=(4, n))))
    state = make_state(n, v=rng.uniform(1, 3, (1, n)), psi=rng.uniform(-3, 3, (1, n)))
    state = np.concatenate([state, state + 0.1], axis=0)  # two worlds
    u = rng.normal(size=(2, n, 3))
    batched = rk4_step(kinematic.hand_point_derivative, read_only(state), u, params, 0.1, 4)
    for b in range(2):
        for i in range(n):
            single = kinematic.KinematicParams(*(np.array([getattr(params, f)[i]]) for f in
                                                 ("lambda_v", "lambda_r", "lambda_z",
                                                  "hand_distance")))
            one = rk4_step(kinematic.hand_point_derivative, state[b:b + 1, i:i + 1],
                           u[b:b + 1, i:i + 1], single, 0.1, 4)
            np.testing.assert_allclose(batched[b, i], one[0, 0], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("field", ["lambda_v", "lambda_r", "lambda_z", "hand_distance"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_params_reject_non_positive_values(field, bad):
    values = {"lambda_v": [1.0], "lambda_r": [1.0], "lambda_z": [1.0], "hand_distance": [1.0]}
    values[field] = [bad]
    with pytest.raises(ValueError, match=field):
        kinematic.KinematicParams(**values)
