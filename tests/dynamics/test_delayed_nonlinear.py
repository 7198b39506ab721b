"""The Eq. 29 delay-differential vehicle against a closed form and an independent solver."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import auv_formation_env as afe
from auv_formation_env.dynamics import delayed_nonlinear as dn


def method_of_steps(v0, c, a, b, tau, u, duration):
    """Reference: scipy DOP853 interval by interval, the delayed term read from the previous
    interval's dense output (the velocity is held at v0 before t = 0)."""
    pieces = []

    def delayed(t):
        s = t - tau
        if s <= 0:
            return v0
        for t0, t1, sol in pieces:
            if t0 <= s <= t1 + 1e-12:
                return sol(s)[3:6]
        raise AssertionError(s)

    def rhs(t, y):
        v = y[3:6]
        return np.concatenate((v, -c * v + a * np.tanh(v) + b * np.tanh(delayed(t)) + u))

    t0, y = 0.0, np.concatenate((np.zeros(3), v0))
    while t0 < duration - 1e-12:
        t1 = min(t0 + tau, duration)
        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-12, atol=1e-12,
                        dense_output=True)
        pieces.append((t0, t1, sol.sol))
        y, t0 = sol.y[:, -1], t1
    return y


def run(params, v0, u, steps):
    x = dn.initial_state(np.zeros((len(v0), 3)), v0, params)
    for _ in range(steps):
        x = dn.step(x, u, params)
    return x


def test_first_interval_matches_the_closed_form():
    """With A = 0, on [0, tau] the delayed term is B tanh(v0): v' = -c v + B tanh(v0) + u."""
    c, b, tau, h = 0.3, 0.6, 0.4, 0.01
    v0, u = np.array([[2.0, -1.0, 0.5]]), np.array([[0.1, 0.2, -0.3]])
    params = dn.DelayedNonlinearParams.build([c], [0.0], [b], [tau], h)
    x = run(params, v0, u, round(tau / h))
    v_inf = (b * np.tanh(v0) + u) / c
    v = v_inf + (v0 - v_inf) * np.exp(-c * tau)
    p = v_inf * tau + (v0 - v_inf) * (1 - np.exp(-c * tau)) / c
    np.testing.assert_allclose(x[0, 3:6], v[0], atol=1e-10)
    np.testing.assert_allclose(x[0, 0:3], p[0], atol=1e-10)


def test_converges_to_the_method_of_steps_reference_at_second_order():
    v0, u = np.array([1.5, -0.7, 0.3]), np.array([0.2, 0.5, -0.1])
    c, a, b, tau, duration = 0.3, -0.4, 0.6, 0.2, 2.0
    reference = method_of_steps(v0, c, a, b, tau, u, duration)
    errors = []
    for h in (0.05, 0.025, 0.0125):
        params = dn.DelayedNonlinearParams.build([c], [a], [b], [tau], h)
        x = run(params, v0[None], u[None], round(duration / h))
        errors.append(np.abs(x[0, :6] - reference).max())
    assert errors[0] < 1e-4
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9), orders


def test_per_agent_lags_in_one_batch_equal_single_agent_runs():
    damping, delays = [0.05, 0.2, 0.1], [0.05, 0.15, 0.3]
    v0 = np.array([[1.0, 0.0, 0.2], [3.0, -1.0, 0.0], [-2.0, 0.5, 0.1]])
    u = np.array([[0.3, 0.0, 0.0], [0.0, -0.2, 0.1], [0.1, 0.1, 0.1]])
    batch = dn.DelayedNonlinearParams.build(damping, [-0.3] * 3, [0.2] * 3, delays, 0.05)
    together = run(batch, v0, u, 40)
    for k in range(3):
        alone = dn.DelayedNonlinearParams.build([damping[k]], [-0.3], [0.2], [delays[k]], 0.05)
        x = run(alone, v0[k:k + 1], u[k:k + 1], 40)
        np.testing.assert_array_equal(together[k, :6], x[0, :6])


def test_history_holds_past_velocities_newest_first():
    params = dn.DelayedNonlinearParams.build([0.1], [0.0], [0.0], [0.1], 0.05)
    x = dn.initial_state(np.zeros((1, 3)), np.ones((1, 3)), params)
    velocities = []
    for _ in range(4):
        velocities.append(x[0, 3:6].copy())
        x = dn.step(x, np.array([[1.0, 0.0, 0.0]]), params)
    history = x[0, 6:].reshape(params.history_length, 3)
    np.testing.assert_array_equal(history, np.array(velocities[::-1][:params.history_length]))


def test_state_delay_must_be_whole_steps():
    with pytest.raises(ValueError, match=r"state_delay.*whole multiples"):
        dn.DelayedNonlinearParams.build([0.1], [0.0], [0.0], [0.07], 0.05)
    with pytest.raises(ValueError, match=r"state_delay.*whole multiples"):
        afe.parallel_env("paper-heterogeneous", state_delay=(0.03,))
    with pytest.raises(ValueError, match=r"linear_damping.*one per follower"):
        afe.parallel_env("paper-heterogeneous", linear_damping=(0.1, 0.2))
    with pytest.raises(ValueError, match=r"nonlinear_gain.*finite"):
        afe.parallel_env("paper-heterogeneous", nonlinear_gain=float("nan"))
    with pytest.raises(ValueError, match=r"linear_damping: got 'x'"):
        afe.parallel_env("paper-heterogeneous", linear_damping="x")
    env = afe.parallel_env("paper-heterogeneous", linear_damping=0.2)
    assert env.scenario.vehicle.linear_damping == (0.2,)


def test_environment_integrates_the_model_and_reports_its_state():
    env = afe.parallel_env("paper-heterogeneous")
    env.reset(seed=0)
    s = env.scenario
    zero = {a: np.zeros(3, dtype=np.float32) for a in env.agents}
    before = env.world.physics.state.copy()
    env.step(zero)
    expected = dn.step(before, np.zeros((1, s.n_followers, 3)), env.world.physics.fleet.params)
    np.testing.assert_array_equal(env.world.physics.state, expected)
    assert env.world.physics.fleet.params.lag.tolist() == [1, 2, 3, 4]
