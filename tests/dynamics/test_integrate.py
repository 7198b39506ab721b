"""The shared RK4 integrator."""

import numpy as np
import pytest

from auv_formation_env.dynamics.integrate import rk4_step

from conftest import read_only


def rotation(state, command, params):
    return np.stack((-state[..., 1], state[..., 0]), axis=-1)


def logistic(state, command, params):
    return state * (1 - state)


def test_fourth_order_convergence_on_known_solutions():
    # x' = (-y, x): exact solution is a rotation; x' = x (1 - x): x(t) = 1 / (1 + (1/x0 - 1) e^-t).
    cases = (
        (rotation, np.array([1.0, 0.0]), lambda t: np.array([np.cos(t), np.sin(t)])),
        (logistic, np.array([0.1]), lambda t: np.array([1 / (1 + 9 * np.exp(-t))])),
    )
    for f, x0, exact in cases:
        errors = []
        for substeps in (10, 20, 40, 80):
            x = rk4_step(f, x0, None, None, dt=4.0, substeps=substeps)
            errors.append(np.max(np.abs(x - exact(4.0))))
        orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert np.all(np.abs(orders - 4.0) < 0.25), orders


def test_never_mutates_its_inputs():
    x0 = read_only(np.array([[1.0, 0.5]]))
    out = rk4_step(rotation, x0, read_only(np.zeros(1)), None, dt=0.1, substeps=3)
    assert not np.shares_memory(out, x0)
    np.testing.assert_array_equal(x0, [[1.0, 0.5]])


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan")])
def test_rejects_non_positive_dt(dt):
    with pytest.raises(ValueError, match="dt"):
        rk4_step(rotation, np.ones(2), None, None, dt=dt)


@pytest.mark.parametrize("substeps", [0, -1, 1.5])
def test_rejects_bad_substeps(substeps):
    with pytest.raises(ValueError, match="substeps"):
        rk4_step(rotation, np.ones(2), None, None, dt=0.1, substeps=substeps)


def test_a_blow_up_is_an_error_naming_the_vehicle():
    def explode(state, command, params):
        return state**3 * 1e200

    state = np.ones((1, 3, 2))
    state[0, 1] = 10.0
    with pytest.raises(FloatingPointError, match=r"\(0, 1\)"):
        with np.errstate(over="ignore", invalid="ignore"):
            rk4_step(explode, state, None, None, dt=1.0)


def test_a_state_beyond_its_bound_is_an_error_naming_the_index():
    def grow(state, command, params):
        return np.where(np.arange(state.shape[-1]) == 1, 1e6, 0.0) * np.ones_like(state)

    state = np.zeros((2, 3, 2))
    bound = np.array([10.0, 10.0])
    np.testing.assert_array_equal(rk4_step(grow, state, None, None, 1e-6, bound=bound)[..., 0], 0)
    with pytest.raises(FloatingPointError, match=r"physical bounds.*\(0, 0\), \(0, 1\)"):
        rk4_step(grow, state, None, None, 1.0, bound=bound)
