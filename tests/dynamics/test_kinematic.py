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


def test_commands_saturate_at_the_limits_and_the_state_stays_within_them():
    params = kinematic.KinematicParams.uniform(1)
    limited = kinematic.KinematicParams(params.lambda_v, params.lambda_r, params.lambda_z,
                                        params.hand_distance, max_speed=3.0, min_speed=0.0,
                                        max_yaw_rate=0.2, max_heave_rate=0.5)
    end = run(make_state(v=1.0), np.array([[[10.0, -2.0, 4.0]]]), limited, 20.0)
    assert end[0, 0, S.index("v")] == pytest.approx(3.0, abs=1e-6)
    assert end[0, 0, S.index("r")] == pytest.approx(-0.2, abs=1e-6)
    assert end[0, 0, S.index("vz")] == pytest.approx(0.5, abs=1e-6)
    end = run(make_state(v=1.0), np.array([[[-5.0, 0.0, 0.0]]]), limited, 20.0)
    assert 0.0 <= end[0, 0, S.index("v")] < 1e-6  # no reversing
    free = run(make_state(v=1.0), np.array([[[10.0, -2.0, 4.0]]]), params, 20.0)
    assert free[0, 0, S.index("v")] > 9.9  # the default is the paper's unlimited model


def test_limits_are_validated():
    base = dict(lambda_v=[1.0], lambda_r=[1.0], lambda_z=[1.0], hand_distance=[1.0])
    for name in ("max_speed", "max_yaw_rate", "max_heave_rate"):
        with pytest.raises(ValueError, match=name):
            kinematic.KinematicParams(**base, **{name: 0.0})
    with pytest.raises(ValueError, match="min_speed"):
        kinematic.KinematicParams(**base, max_speed=2.0, min_speed=2.0)


def _fleet_run(limits, actions_at, steps):
    """The kinematic fleet of paper-homogeneous for ``steps`` control steps; returns the peak
    |state| entries, or the FloatingPointError."""
    from auv_formation_env.core.fleet import make_fleet
    from auv_formation_env.task.scenario import get_scenario

    scenario = get_scenario("paper-homogeneous", limits=limits)
    first = actions_at(0)
    fleet = make_fleet(scenario, first.shape[0])
    positions = np.zeros((first.shape[0], fleet.n, 3))
    positions[..., 1] = 5.0 * np.arange(fleet.n)
    state = fleet.initial_state(positions, 0.0, scenario.initial_speed)
    low, high = state.min(axis=(0, 1)), state.max(axis=(0, 1))
    for k in range(steps):
        state = fleet.step(state, actions_at(k), fleet.position_velocity(state))
        low, high = np.minimum(low, state.min(axis=(0, 1))), np.maximum(high,
                                                                        state.max(axis=(0, 1)))
    assert np.all(np.isfinite(state))
    return scenario, low, high


def test_the_limited_fleet_stays_finite_and_within_its_limits_for_10000_steps():
    """Constant actions (every corner of the action box, and the issue's +-0.2) and random
    actions, 10,000 steps (500 s) each, in one batch of worlds."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                       float)
    constant = np.concatenate((corners, [[0.2, 0.2, 0.2], [-0.2, 0.2, -0.2]]))
    rng = np.random.default_rng(7)
    n = 4

    def actions_at(k):
        random = rng.uniform(-1, 1, size=(2, n, 3))
        return np.concatenate((np.broadcast_to(constant[:, None], (len(constant), n, 3)),
                               random))

    scenario, low, high = _fleet_run("saturate", actions_at, 10_000)
    tol = 1e-9
    assert low[S.index("v")] >= -tol and high[S.index("v")] <= scenario.max_speed + tol
    yaw = np.radians(scenario.max_yaw_rate_deg)
    assert -yaw - tol <= low[S.index("r")] and high[S.index("r")] <= yaw + tol
    assert -scenario.max_heave_rate - tol <= low[S.index("vz")]
    assert high[S.index("vz")] <= scenario.max_heave_rate + tol
    reach = scenario.max_speed * 10_000 * scenario.dt + 50.0
    for name in ("x", "y"):
        assert max(-low[S.index(name)], high[S.index(name)]) <= reach


def test_the_unlimited_model_runs_away_and_the_guard_names_it():
    """limits = "none" is the paper's Eq. 11: under a constant 0.2 action the speed grows, then
    r' ~ r^2 runs away; the guard stops it at the physical bound, naming the vehicles."""
    actions = np.full((1, 4, 3), 0.2)
    with pytest.raises(FloatingPointError, match=r"physical bounds.*\(0, 0\)"):
        _fleet_run("none", lambda k: actions, 10_000)


def test_scenario_limits_field_is_validated():
    from auv_formation_env.task.scenario import get_scenario

    with pytest.raises(ValueError, match=r"limits: got 'off'; allowed: saturate, none"):
        get_scenario("paper-homogeneous", limits="off")
