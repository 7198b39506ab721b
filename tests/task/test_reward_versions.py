"""Environment versions of the reward: v1 is the reward before v2 existed, bit for bit; v2 adds
the potential-based progress term (which telescopes) and the action-rate penalty, and changes
nothing else, on both backends and through the VecEnv's partial resets."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from auv_formation_env import envs
from auv_formation_env.core.task import TERMS
from auv_formation_env.core.world import BatchedWorld
from auv_formation_env.task.scenario import get_scenario
from auv_formation_env.task.versions import LEARNABLE_REWARDS, VERSIONS, versioned
from auv_formation_env.vector import make_vec_env

GOLDEN = json.loads((Path(__file__).parent / "data" / "v1_reward_digests.json").read_text())
BACKENDS = ["numpy", "numba"]


def module(preset: str, version: int):
    return getattr(envs, f"{preset.replace('-', '_')}_v{version}")


def reward_digest(env) -> str:
    """The episode the golden file was measured on (its ``about`` says how)."""
    rng = np.random.default_rng(11)
    env.reset(seed=3)
    h = hashlib.sha256()
    while env.agents:
        _, rewards, *_ = env.step({a: rng.uniform(-1.2, 1.2, 3) for a in env.agents})
        h.update(np.array([rewards[a] for a in sorted(rewards)], dtype=float).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("preset", sorted(GOLDEN["digests"]))
def test_v1_rewards_are_the_rewards_before_v2_bit_for_bit(preset):
    env = module(preset, 1).parallel_env(duration=2.0, backend="numpy")
    assert reward_digest(env) == GOLDEN["digests"][preset]


def test_every_version_has_a_module_for_every_preset():
    presets = {p for p, _ in envs.ENVIRONMENTS.values()}
    for preset in presets:
        for version in VERSIONS:
            made = module(preset, version).parallel_env()
            assert made.metadata["name"].endswith(f"_v{version}")


def _run(scenario, backend, steps=120, seed=4, worlds=2):
    world = BatchedWorld(scenario, batch=worlds, backend=backend)
    world.reset(seed)
    rng = np.random.default_rng(1)
    snap = world.snapshot  # the reset state's error, from the truth (not the task's memory)
    slot = snap.reference_position[:, None, :] + snap.agent_offset
    errors = [np.linalg.norm(snap.agent_position - slot, axis=-1)]
    blocks, actions = [], []
    for _ in range(steps):
        a = rng.uniform(-1, 1, (worlds, world.n_agents, 3))
        result = world.step(a)
        blocks.append(result.block.copy())
        actions.append(np.clip(a, -1, 1))
        errors.append(result.formation_error.copy())
    return np.array(blocks), np.array(actions), np.array(errors)


@pytest.mark.parametrize("backend", BACKENDS)
def test_progress_term_telescopes_to_the_potential_difference(backend):
    s = get_scenario("paper-homogeneous", **versioned(2, {"duration": 10.0}))
    blocks, _, errors = _run(s, backend)
    c, gamma = s.rewards.formation_progress, s.rewards.progress_discount
    progress = blocks[:, TERMS.index("formation_progress")]
    T = len(progress)
    discounted = np.einsum("t,twa->wa", gamma ** np.arange(T), progress)
    phi = -c * errors
    np.testing.assert_allclose(discounted, gamma**T * phi[-1] - phi[0], rtol=0, atol=1e-9)
    # per step: gamma Phi(s') - Phi(s)
    np.testing.assert_allclose(progress, gamma * phi[1:] - phi[:-1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_action_rate_charges_the_change_and_not_the_first_step(backend):
    s = get_scenario("paper-homogeneous", **versioned(2, {"duration": 10.0}))
    blocks, actions, _ = _run(s, backend, steps=30)
    rate = blocks[:, TERMS.index("action_rate")]
    assert np.all(rate[0] == 0.0)
    change = np.sum((actions[1:] - actions[:-1]) ** 2, axis=-1)
    np.testing.assert_allclose(rate[1:], -s.rewards.action_rate * change, rtol=1e-15, atol=0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_v2_differs_from_v1_by_its_two_terms_only(backend):
    v1 = get_scenario("paper-homogeneous", duration=5.0)
    v2 = get_scenario("paper-homogeneous", **versioned(2, {"duration": 5.0}))
    b1, _, e1 = _run(v1, backend, steps=60)
    b2, _, e2 = _run(v2, backend, steps=60)
    reward = len(TERMS) + 5  # the total's row
    added = b2[:, TERMS.index("formation_progress")] + b2[:, TERMS.index("action_rate")]
    np.testing.assert_allclose(b2[:, reward] - b1[:, reward], added, rtol=0, atol=1e-9)
    assert np.array_equal(e1, e2)  # the same episode: metrics unchanged
    assert np.array_equal(b1[:, len(TERMS):reward], b2[:, len(TERMS):reward])
    assert np.all(b1[:, TERMS.index("formation_progress")] == 0.0)


def test_numba_and_numpy_v2_terms_agree_bit_for_bit():
    s = get_scenario("paper-random-delay", **versioned(2, {"duration": 4.0}))
    a, _, _ = _run(s, "numpy", steps=60, worlds=3)
    b, _, _ = _run(s, "numba", steps=60, worlds=3)
    assert np.array_equal(a, b)


def test_a_partial_reset_measures_progress_from_the_new_episodes_start():
    """World 0 of a VecEnv after its first episode ends plays the ParallelEnv's next episode,
    stateful terms included (the first step after an auto-reset is not charged for the
    previous episode's error or action)."""
    duration = 1.0
    vec = make_vec_env("paper-homogeneous", n_envs=2, seed=9,
                       **versioned(2, {"duration": duration}))
    single = module("paper-homogeneous", 2).parallel_env(duration=duration)
    rng = np.random.default_rng(0)
    agents = vec.n_agents
    vec.reset()
    steps = round(duration / vec.world.scenario.dt)
    plan = rng.uniform(-1, 1, (2 * steps, 2 * agents, 3)).astype(np.float32)
    vec_rewards = [vec.step(a)[1].reshape(2, agents)[0] for a in plan]
    single.reset(seed=9)
    expected = []
    for t, a in enumerate(plan):
        if not single.agents:
            single.reset()
        acts = dict(zip(single.agents, a[:agents].astype(float), strict=True))
        _, rewards, *_ = single.step(acts)
        expected.append([rewards[n] for n in single.possible_agents])
        assert t < 2 * steps
    np.testing.assert_array_equal(np.array(vec_rewards), np.array(expected, dtype=np.float32))


def test_a_callers_rewards_update_the_versions_weights_key_by_key():
    s = module("paper-homogeneous", 2).parallel_env(rewards={"success": 2.0}).scenario
    assert s.rewards.success == 2.0
    assert s.rewards.formation_progress == LEARNABLE_REWARDS["formation_progress"]


def test_bad_discount_is_refused_with_its_name():
    from auv_formation_env.validation import InputError

    with pytest.raises(InputError, match=r"rewards\.progress_discount: got 1\.5"):
        get_scenario("paper-homogeneous", rewards={"progress_discount": 1.5})
