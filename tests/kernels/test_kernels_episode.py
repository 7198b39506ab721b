"""Whole episodes on the numba backend against the numpy reference, and the API, seeding and
guard tests on the numba backend.

Bit for bit for the double integrator and the kinematic model (every compiled step is the
reference's arithmetic in its order, and cos and sin agree to the bit here); within 1e-9 for
the 6-DoF and Eq. 29 models, whose steps call atan2, exp, asin (the kernels' own vectorisable
ones, kernels/vmath.py, for the 6-DoF) and tanh where numpy uses its own SIMD loops, so the last
bit of a few values differs and the difference grows, slowly, along the episode (the 6-DoF
derivative agrees to 1e-12, tests/kernels/test_kernels_torpedo.py). The channel, observation,
metrics and rewards are exact, and so are the float32 observations the VecEnv asks for.
"""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from auv_formation_env.backend import resolve_backend
from auv_formation_env.core.world import BatchedWorld
from auv_formation_env.environment import AUVFormationEnv
from auv_formation_env.task.scenario import get_scenario

pytest.importorskip("numba")

BASE = dict(topology={"kind": "ring"}, neighbour_slots=2, initial_depth=20.0,
            region_radius=1e6, terminate_on_collision=False)
CASES = {
    "6dof-acoustic-gilbert": dict(model="fossen6dof", n_followers=5, initial_speed=1.5,
                                  delay={"kind": "acoustic"},
                                  loss={"kind": "gilbert_elliott"}, period=0.5, phase="tdma"),
    "6dof-velocity-leader": dict(model="fossen6dof", n_followers=4, initial_speed=1.5,
                                 action_level="velocity", leader="agent",
                                 delay={"kind": "constant", "tau": 0.5}),
    "kinematic-per-link-bernoulli": dict(model="kinematic", n_followers=4,
                                         delay={"kind": "per_link", "tau_min": 0.1,
                                                "tau_max": 1.3},
                                         loss={"kind": "bernoulli", "p": 0.3}),
    "kinematic-velocity-switching": dict(model="kinematic", n_followers=4,
                                         action_level="velocity",
                                         topology={"kind": "ring", "switching": "random",
                                                   "switching_pool": ("ring", "line", "star"),
                                                   "mean_dwell": 1.0},
                                         neighbour_slots=4),
    "double-integrator-proximity": dict(model="double_integrator", n_followers=6,
                                        topology={"kind": "proximity", "comm_range": 60.0},
                                        neighbour_slots=6,
                                        delay={"kind": "uniform", "tau_max": 2.0}),
    "delayed-nonlinear": dict(model="delayed_nonlinear", n_followers=4,
                              action_level="velocity"),
}


def run(scenario, backend, steps=120):
    """Three worlds, seeded, random actions; world 1 restarts halfway."""
    world = BatchedWorld(scenario, batch=3, backend=backend)
    out = [world.reset(11)]
    rng = np.random.default_rng(5)
    for k in range(steps):
        if k == steps // 2:
            world.reset_worlds([1], [99])
        r = world.step(rng.uniform(-1, 1, (3, world.n_agents, 3)))
        out += [r.observation, r.reward[..., None], r.formation_error[..., None],
                r.min_separation[..., None]]
    return np.concatenate([o.reshape(3, -1) for o in out], axis=1), world


@pytest.mark.parametrize("name", list(CASES))
def test_episodes_match_the_reference(name):
    scenario = get_scenario("paper-homogeneous", **{**BASE, **CASES[name]})
    expected, ref = run(scenario, "numpy")
    got, compiled = run(scenario, "numba")
    if scenario.model in ("fossen6dof", "delayed_nonlinear"):
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    else:
        np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(compiled.physics.channel.sent, ref.physics.channel.sent)


def observations(scenario, backend, dtype, steps=30):
    world = BatchedWorld(scenario, batch=3, backend=backend, observation_dtype=dtype)
    out = [world.reset(11)]
    rng = np.random.default_rng(5)
    out += [world.step(rng.uniform(-1, 1, (3, world.n_agents, 3))).observation
            for _ in range(steps)]
    return np.stack(out)


def test_float32_observations_are_the_reference_cast_once():
    scenario = get_scenario("paper-homogeneous",
                            **{**BASE, **CASES["kinematic-per-link-bernoulli"]})
    wide = observations(scenario, "numpy", np.float64)
    for backend in ("numpy", "numba"):
        narrow = observations(scenario, backend, np.float32)
        assert narrow.dtype == np.float32
        np.testing.assert_array_equal(narrow, wide.astype(np.float32))


def test_float32_observations_beyond_its_range_are_clipped_not_inf():
    from auv_formation_env.kernels.observation_build import build
    from auv_formation_env.task.observation import FLOAT32_MAX, as_float32

    rng = np.random.default_rng(0)
    shapes = [(1, 2, 3), (1, 2, 3), (1, 2, 6), (1, 2, 3), (1, 3), (1, 3)]
    own = [rng.normal(size=s) * 1e300 for s in shapes]
    links = [np.ones((1, 2), bool), rng.normal(size=(1, 2)) * 1e300, np.ones((1, 2)),
             rng.normal(size=(1, 2, 9)) * 1e300, rng.normal(size=(1, 2, 6)),
             rng.normal(size=(1, 3, 3))]
    slots = [np.array([[[0], [1]]]), np.ones((1, 2, 1), bool), np.array([[[1], [2]]]),
             np.zeros((1, 2, 1), bool)]
    wide, narrow = np.empty((1, 2, 41)), np.empty((1, 2, 41), np.float32)
    build(*own, *links, *slots, np.inf, wide)
    build(*own, *links, *slots, FLOAT32_MAX, narrow)
    assert np.isfinite(narrow).all() and np.abs(narrow).max() == np.float32(FLOAT32_MAX)
    np.testing.assert_array_equal(narrow, as_float32(wide))


def test_world_in_a_batch_is_the_world_alone():
    scenario = get_scenario("paper-homogeneous", **{**BASE, **CASES["6dof-acoustic-gilbert"]})
    batch = BatchedWorld(scenario, batch=3, backend="numba")
    alone = BatchedWorld(scenario, batch=1, backend="numba")
    batch.reset([4, 5, 6])
    alone.reset([5])
    rng = np.random.default_rng(0)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (3, batch.n_agents, 3))
        a, b = batch.step(actions), alone.step(actions[1:2])
        np.testing.assert_array_equal(a.observation[1:2], b.observation)


@pytest.mark.parametrize("model, level", [("fossen6dof", "acceleration"),
                                          ("fossen6dof", "actuator"),
                                          ("kinematic", "acceleration"),
                                          ("double_integrator", "velocity")])
def test_parallel_api_on_numba(model, level):
    env = AUVFormationEnv("paper-homogeneous", backend="numba", model=model,
                          action_level=level, duration=3.0,
                          initial_speed=1.5 if model == "fossen6dof" else 5.0)
    parallel_api_test(env, num_cycles=40)


def test_seed_test_on_numba():
    parallel_seed_test(lambda: AUVFormationEnv("paper-random-delay", backend="numba",
                                               duration=4.0))


def test_nan_action_names_the_agent_on_numba():
    env = AUVFormationEnv("paper-homogeneous", backend="numba", model="fossen6dof",
                          initial_speed=1.5)
    env.reset(seed=0)
    actions = {a: np.zeros(3) for a in env.agents}
    actions["follower_2"] = np.array([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="follower_2"):
        env.step(actions)


def test_backend_setting(monkeypatch):
    monkeypatch.setenv("AUV_FORMATION_BACKEND", "numba")
    assert resolve_backend() == "numba" and resolve_backend("numpy") == "numpy"
    monkeypatch.setenv("AUV_FORMATION_BACKEND", "fortran")
    with pytest.raises(ValueError, match=r"AUV_FORMATION_BACKEND.*allowed: numpy, numba"):
        resolve_backend()
    with pytest.raises(ValueError, match="backend: got 'c'"):
        AUVFormationEnv("paper-homogeneous", backend="c")


def test_import_does_not_import_numba():
    import subprocess
    import sys

    code = "import auv_formation_env, sys; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_default_backend_is_numba_and_numpy_without_it(monkeypatch):
    import importlib.util

    monkeypatch.delenv("AUV_FORMATION_BACKEND", raising=False)
    assert resolve_backend() == "numba"
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "numba" else real(name, *a))
    assert resolve_backend() == "numpy"
