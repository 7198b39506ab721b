"""The compiled 6-DoF model and fleet step against the numpy reference (property tests over
random states, commands, vehicles and currents), and the compiled guard."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_formation_env.core.compiled_fleet import CompiledFossen6DofFleet
from auv_formation_env.core.fleet import Fossen6DofFleet
from auv_formation_env.dynamics import fossen6dof
from auv_formation_env.dynamics.vehicles import get_vehicle
from auv_formation_env.kernels import torpedo_derivative
from auv_formation_env.task.scenario import get_scenario

pytest.importorskip("numba")
VEHICLES = ("remus100", "remus600-scaled")


def random_states(rng, shape, scale):
    """States over the envelope (and beyond it when scale > 1): any attitude, speeds to 3 m/s
    forward and 1 m/s across, rates to 1 rad/s, actuators within and outside their limits."""
    state = np.zeros((*shape, 16))
    state[..., 0:3] = rng.normal(0, 100, (*shape, 3))
    q = rng.normal(size=(*shape, 4))
    state[..., 3:7] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    state[..., 7] = rng.uniform(-0.5, 3.0, shape) * scale
    state[..., 8:10] = rng.normal(0, 0.5, (*shape, 2)) * scale
    state[..., 10:13] = rng.normal(0, 0.3, (*shape, 3)) * scale
    state[..., 13:15] = rng.uniform(-0.6, 0.6, (*shape, 2))
    state[..., 15] = rng.uniform(-300, 2000, shape)
    return state


def reference_and_compiled(params, state, command):
    expected = fossen6dof.derivative(state, command, params)
    got = torpedo_derivative.derivative(np.ascontiguousarray(state), np.ascontiguousarray(command),
                             *torpedo_derivative.pack(params))
    return expected, got


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([0.01, 1.0, 5.0]),
       current=st.sampled_from([(0.0, 0.0, 0.0), (0.3, -0.2, 0.05)]),
       strips=st.sampled_from(["exact", "strips", "mixed"]))
def test_derivative_agrees_to_1e12(seed, scale, current, strips):
    rng = np.random.default_rng(seed)
    names = [VEHICLES[k] for k in rng.integers(0, 2, 3)]
    specs = [get_vehicle(n) for n in names]
    if strips != "exact":
        from dataclasses import replace

        specs = [replace(s, crossflow="strips") if strips == "strips" or k == 1 else s
                 for k, s in enumerate(specs)]
    params = fossen6dof.Fossen6DofParams.from_specs(specs, current=current)
    state = random_states(rng, (4, 3), scale)
    command = np.stack((rng.uniform(-0.8, 0.8, (4, 3)), rng.uniform(-0.8, 0.8, (4, 3)),
                        rng.uniform(-500, 2500, (4, 3))), axis=-1)
    expected, got = reference_and_compiled(params, state, command)
    # 1e-12 relative to each component's size over the batch (entries that cancel to ~0 are
    # judged against the size of their component, not against zero).
    size = np.maximum(np.abs(expected).max(axis=(0, 1)), 1e-300)
    assert np.all(np.abs(got - expected) <= 1e-12 * size), np.abs(got - expected).max()


def fleets(level, n=3, worlds=2, **extra):
    scenario = get_scenario("paper-homogeneous", model="fossen6dof", action_level=level,
                            n_followers=n, neighbour_slots=2, topology={"kind": "ring"},
                            vehicles=("remus100", "remus600-scaled"), **extra)
    return Fossen6DofFleet(scenario, worlds), CompiledFossen6DofFleet(scenario, worlds)


#: More worlds than two lane groups of 32 (``kernels.torpedo_derivative.CHUNK``), the last one
#: partial.
MANY = 70


@pytest.mark.parametrize("level", ["acceleration", "velocity", "actuator"])
def test_many_worlds_fill_several_lane_groups_and_agree(level):
    reference, compiled = fleets(level, worlds=MANY)
    rng = np.random.default_rng(3)
    state = np.concatenate((random_states(rng, (MANY, 3), 1.0),
                            rng.normal(0, 0.5, (MANY, 3, 3))), axis=-1)
    actions = rng.uniform(-1, 1, (MANY, 3, 3))
    expected = reference.step(state, actions, reference.position_velocity(state))
    got = compiled.step(state, actions, compiled.position_velocity(state))
    size = np.maximum(np.abs(expected).max(axis=(0, 1)), 1e-300)
    assert np.all(np.abs(got - expected) <= 1e-11 * size)
    # each world is the world alone
    _, alone = fleets(level, worlds=1)
    for w in (0, 31, 32, 63, 64, MANY - 1):
        np.testing.assert_array_equal(alone.step(state[w:w + 1], actions[w:w + 1], None)[0],
                                      got[w])


@pytest.mark.parametrize("world, agent", [(33, 1), (MANY - 1, 2)])
def test_guard_names_the_world_and_agent_in_any_lane_group(world, agent):
    reference, compiled = fleets("acceleration", worlds=MANY)
    state = reference.initial_state(np.zeros((MANY, 3, 3)), 0.0, 1.5)
    state[world, agent, 9] = np.nan
    messages = []
    for fleet in (reference, compiled):
        with pytest.raises(FloatingPointError) as info:
            fleet.step(state, np.zeros((MANY, 3, 3)), fleet.position_velocity(state))
        messages.append(str(info.value))
    assert messages[0] == messages[1] and f"({world}, {agent})" in messages[1]


@pytest.mark.parametrize("level", ["acceleration", "velocity", "actuator"])
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_fleet_step_with_autopilot_agrees(level, seed):
    rng = np.random.default_rng(seed)
    reference, compiled = fleets(level)
    vehicles = random_states(rng, (2, 3), 1.0)
    integrators = rng.normal(0, 0.5, (2, 3, 3))
    state = np.concatenate((vehicles, integrators), axis=-1)
    actions = rng.uniform(-1, 1, (2, 3, 3))
    expected = reference.step(state, actions, reference.position_velocity(state))
    got = compiled.step(state, actions, compiled.position_velocity(state))
    size = np.maximum(np.abs(expected).max(axis=(0, 1)), 1e-300)
    assert np.all(np.abs(got - expected) <= 1e-11 * size)
    pv = reference.position_velocity(expected)
    np.testing.assert_allclose(compiled.position_velocity(got), pv, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(compiled.attitude(got, None), reference.attitude(expected, pv),
                               rtol=1e-11, atol=1e-11)


def test_outputs_are_recomputed_after_an_in_place_reset():
    _, compiled = fleets("velocity")
    state = compiled.initial_state(np.zeros((2, 3, 3)), 0.0, 1.5)
    new = compiled.step(state, np.zeros((2, 3, 3)), compiled.position_velocity(state))
    before = compiled.position_velocity(new).copy()
    new[:] = compiled.initial_state(np.ones((2, 3, 3)) * 7.0, 0.0, 1.5)  # as Physics.start
    assert not np.array_equal(compiled.position_velocity(new), before)
    np.testing.assert_array_equal(compiled.position_velocity(new)[..., 0:3], 7.0)


@pytest.mark.parametrize("bad", [np.nan, 1e9])
def test_guard_names_the_world_and_agent_like_the_reference(bad):
    reference, compiled = fleets("velocity")
    state = reference.initial_state(np.zeros((2, 3, 3)), 0.0, 1.5)
    state[1, 2, 8] = bad  # sway speed of world 1, vehicle 2: NaN, or beyond 1,500 m/s
    messages = []
    for fleet in (reference, compiled):
        with pytest.raises(FloatingPointError) as info:
            fleet.step(state, np.zeros((2, 3, 3)), fleet.position_velocity(state))
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "(1, 2)" in messages[1]


def test_parallel_worlds_give_the_serial_results(monkeypatch):
    serial = fleets("acceleration", worlds=MANY)[1]
    monkeypatch.setenv("AUV_FORMATION_THREADS", "2")
    parallel = fleets("acceleration", worlds=MANY)[1]
    assert parallel._step is not serial._step
    rng = np.random.default_rng(1)
    state = np.concatenate((random_states(rng, (MANY, 3), 1.0), np.zeros((MANY, 3, 3))),
                           axis=-1)
    actions = rng.uniform(-1, 1, (MANY, 3, 3))
    np.testing.assert_array_equal(serial.step(state, actions, None),
                                  parallel.step(state, actions, None))
