"""The permutation-invariant policy: slot order and invalid slots change nothing, one model acts
at any K, team sizes mix in one VecEnv; and the loss-kind randomisation."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from auv_formation_env.task.observation import ObservationLayout

# One worker runs the whole module: its module-scoped fixture `trained_k4` is built once.
pytestmark = pytest.mark.xdist_group("test_learning")


@pytest.fixture(scope="module")
def trained_k4(tmp_path_factory):
    """A set-extractor PPO model trained briefly at K = 4 and saved as train/ppo.py saves it."""
    import torch
    from stable_baselines3 import PPO

    from auv_formation_env.learning.extractor import policy_kwargs
    from auv_formation_env.vector import make_vec_env

    torch.manual_seed(0)
    env = make_vec_env("paper-homogeneous", n_envs=2, seed=0, duration=2.0,
                       topology={"kind": "complete"})
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=128, n_epochs=1, seed=0,
                policy_kwargs=policy_kwargs(16, [16]), device="cpu")
    model.learn(256)
    path = tmp_path_factory.mktemp("set") / "model.zip"
    model.save(str(path))
    return path


def observations(slots: int, n_followers: int, steps: int = 30) -> np.ndarray:
    """Real observations with some valid and some empty slots: a complete graph, delayed."""
    from auv_formation_env.vector import make_vec_env

    env = make_vec_env("paper-homogeneous", n_envs=2, seed=3, n_followers=n_followers,
                       neighbour_slots=slots, topology={"kind": "random"},
                       delay={"kind": "uniform", "tau_max": 0.8})
    obs = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, (env.num_envs, 3)))
    return obs


def permute_slots(obs: np.ndarray, order: np.ndarray) -> np.ndarray:
    layout = ObservationLayout((obs.shape[-1] - ObservationLayout(0).own_size)
                               // ObservationLayout(0).slot_size)
    slots = obs[:, layout.own_size:].reshape(len(obs), layout.slots, layout.slot_size)
    return np.concatenate((obs[:, :layout.own_size],
                           slots[:, order].reshape(len(obs), -1)), axis=1)


def test_permuting_the_slots_leaves_the_action_unchanged(trained_k4):
    from auv_formation_env.app.policies import resolve_policy

    policy = resolve_policy(f"ppo:{trained_k4}", 4, 2.0)
    obs = observations(slots=6, n_followers=6)
    layout = ObservationLayout(6)
    valid = layout.decode(obs)["valid"]
    assert valid.any(axis=1).all() and (valid.sum(axis=1) >= 2).any()  # something to permute
    base = policy.predict(obs)[0]
    rng = np.random.default_rng(1)
    for _ in range(5):
        order = rng.permutation(6)
        # Equal up to the float32 rounding of the mean's sum in another order.
        np.testing.assert_allclose(policy.predict(permute_slots(obs, order))[0], base,
                                   atol=1e-5, rtol=0)
    assert np.abs(base).max() > 0.01  # not a policy that ignores everything


def test_an_invalid_slot_has_no_effect_whatever_its_content(trained_k4):
    from auv_formation_env.app.policies import resolve_policy

    policy = resolve_policy(f"ppo:{trained_k4}", 4, 2.0)
    obs = observations(slots=6, n_followers=6)
    layout = ObservationLayout(6)
    base = policy.predict(obs)[0]
    slots = obs[:, layout.own_size:].reshape(len(obs), 6, layout.slot_size).copy()
    invalid = slots[..., layout.slot["valid"].start] == 0
    assert invalid.any()
    rng = np.random.default_rng(2)
    for fill in (rng.normal(0, 1e3, slots.shape), np.full(slots.shape, np.nan),
                 np.full(slots.shape, 3e38)):
        junk = np.where(invalid[..., None], fill, slots)
        junk[..., layout.slot["valid"].start] = slots[..., layout.slot["valid"].start]
        changed = np.concatenate((obs[:, :layout.own_size], junk.reshape(len(obs), -1)), axis=1)
        np.testing.assert_array_equal(policy.predict(changed.astype(np.float32))[0], base)


def test_a_model_trained_at_k4_runs_at_k9_and_padding_changes_nothing(trained_k4):
    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.learning.mixed import pad_slots
    from auv_formation_env.vector import make_vec_env

    policy = resolve_policy(f"ppo:{trained_k4}", 4, 2.0)
    assert policy.model.observation_space.shape == (ObservationLayout(4).size,)
    env = make_vec_env("paper-homogeneous", n_envs=2, seed=5, n_followers=9,
                       neighbour_slots=9, topology={"kind": "random"})
    obs = env.reset()
    for _ in range(40):
        actions = policy.predict(obs)[0]
        assert actions.shape == (env.num_envs, 3) and np.isfinite(actions).all()
        obs, *_ = env.step(actions)
    assert ObservationLayout(9).decode(obs)["valid"].sum(axis=1).max() > 4  # K = 9 really used
    # Empty slots appended (what MixedVecEnv does) leave every action bit for bit the same.
    np.testing.assert_array_equal(policy.predict(pad_slots(obs, 12))[0], policy.predict(obs)[0])
    with pytest.raises(ValueError, match="19 \\+ 22 K"):
        policy.predict(obs[:, :-1])


def test_mixed_vec_env_pads_every_team_to_the_largest_k():
    from auv_formation_env.learning.mixed import MixedVecEnv
    from auv_formation_env.vector import make_vec_env

    parts = [make_vec_env("paper-homogeneous", n_envs=2, seed=0, n_followers=n,
                          neighbour_slots=n, topology={"kind": "complete"}, duration=0.5)
             for n in (2, 3)]
    env = MixedVecEnv(parts)
    assert env.num_envs == 2 * 2 + 2 * 3
    assert env.observation_space.shape == (ObservationLayout(3).size,)
    obs = env.reset()
    for _ in range(9):  # to the 0.5 s end (dt = 0.05 s): terminal observations padded too
        assert not env.step(np.zeros((env.num_envs, 3)))[2].any()
    obs, reward, done, infos = env.step(np.zeros((env.num_envs, 3)))
    assert obs.shape == (10, ObservationLayout(3).size) and reward.shape == done.shape == (10,)
    assert done.all() and all(i["terminal_observation"].shape == obs.shape[1:] for i in infos)
    fields = ObservationLayout(3).decode(obs)
    assert (fields["valid"][:4, 2] == 0).all()  # the 2-follower team's third slot is padding
    np.testing.assert_array_equal(obs[:4, ObservationLayout(2).size:], 0.0)
    assert env.last_formation_error.shape == (10,)


def test_loss_kind_randomisation_draws_bursty_channels_with_the_drawn_mean():
    from auv_formation_env.core.episode import draw_conditions
    from auv_formation_env.task.scenario import get_scenario

    scenario = get_scenario("paper-homogeneous", randomisation={
        "loss_range": (0.0, 0.2), "loss_kinds": ("bernoulli", "gilbert_elliott")})
    kinds, means = [], []
    for seed in range(40):
        drawn = draw_conditions(scenario, np.random.default_rng(seed)).loss
        kinds.append(drawn.kind)
        means.append(drawn.mean_loss)
        # Independent replication of the draw: mean first, then the kind.
        rng = np.random.default_rng(seed)
        mean = rng.uniform(0.0, 0.2)
        kind = ("bernoulli", "gilbert_elliott")[int(rng.integers(2))]
        assert drawn.kind == kind and drawn.mean_loss == pytest.approx(mean, rel=1e-12)
        if kind == "gilbert_elliott":
            assert (drawn.loss_bad, drawn.loss_good, drawn.p_bad_to_good) == (1.0, 0.0, 0.3)
    assert set(kinds) == {"bernoulli", "gilbert_elliott"} and max(means) <= 0.2


def test_presets_without_loss_kinds_draw_as_before():
    """paper-random-delay's conditions, replicated from the draw order before loss_kinds."""
    from auv_formation_env.core.episode import draw_conditions
    from auv_formation_env.task.scenario import get_scenario

    scenario = get_scenario("paper-random-delay")
    r = scenario.randomisation
    assert r.loss_kinds == ()
    for seed in range(20):
        drawn = draw_conditions(scenario, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        kind = r.delay_kinds[int(rng.integers(len(r.delay_kinds)))]
        tau = rng.uniform(*r.tau_range)
        p = rng.uniform(*r.loss_range)
        assert (drawn.delay.kind, drawn.delay.max_delay, drawn.loss.kind, drawn.loss.p) == (
            kind, tau, "bernoulli", p)


@pytest.mark.parametrize("bad, fragment", [
    ({"loss_kinds": ("bursty",)}, "randomisation.loss_kinds: got 'bursty'"),
    ({"loss_kinds": ("gilbert_elliott",), "loss_range": (0.0, 1.0)}, "randomisation.loss_range"),
])
def test_loss_kinds_are_validated(bad, fragment):
    from auv_formation_env.task.scenario import get_scenario

    with pytest.raises(ValueError, match=fragment.replace("(", "\\(")):
        get_scenario("paper-homogeneous", randomisation=bad)


def test_evaluate_takes_a_toml_scenario(tmp_path):
    """The zero-shot team-size scenario of the README (8 followers, K = 8) through evaluate."""
    from pathlib import Path

    from auv_formation_env.app.cli import main

    toml = Path(__file__).resolve().parents[2] / "docs" / "learned" / "eight-random.toml"
    out = tmp_path / "evaluation"
    assert main(["evaluate", "--scenarios", str(toml), "--policies", "zero", "predictor",
                 "--delays", "0.5", "--topologies", "random", "--seed-list", "1000",
                 "--duration", "1", "--out", str(out), "--no-progress", "--workers", "1"]) == 0
    rows = (out / "episodes.csv").read_text().splitlines()
    assert len(rows) == 3 and str(toml) in rows[1]


def test_the_sum_pool_counts_neighbours_where_mean_and_max_cannot():
    """Two valid slots with the same content against one: the mean and max pools are equal, the
    sum pool (with pools=(mean, max, sum)) is twice as large; invalid slots add nothing."""
    import gymnasium as gym
    import torch

    from auv_formation_env.learning.extractor import SlotSetExtractor
    from auv_formation_env.task.observation import ObservationLayout

    layout = ObservationLayout(3)
    space = gym.spaces.Box(-np.inf, np.inf, (layout.size,), np.float32)
    torch.manual_seed(0)
    extractor = SlotSetExtractor(space, hidden=8, pools=("mean", "max", "sum"))
    assert extractor.features_dim == 4 * 8 + 1
    rng = np.random.default_rng(0)
    slot = rng.normal(size=layout.slot_size).astype(np.float32)
    slot[layout.slot["valid"].start] = 1.0
    own = rng.normal(size=layout.own_size).astype(np.float32)
    empty = np.zeros(layout.slot_size, dtype=np.float32)
    one = np.concatenate((own, slot, empty, empty))
    two = np.concatenate((own, slot, slot, empty))
    with torch.no_grad():
        f1, f2 = extractor(torch.as_tensor(np.stack((one, two))))
    own_mean_max = slice(0, 3 * 8)
    assert torch.allclose(f1[own_mean_max], f2[own_mean_max], atol=1e-6)
    assert torch.allclose(f2[24:32], 2 * f1[24:32], atol=1e-6)
    with pytest.raises(Exception, match="pools: got"):
        SlotSetExtractor(space, pools=("median",))


def test_fast_tanh_is_tanh_with_tanhs_gradient():
    import torch

    from auv_formation_env.learning.extractor import FastTanh

    x = torch.linspace(-12, 12, 4001, dtype=torch.float32, requires_grad=True)
    y = FastTanh()(x)
    assert torch.allclose(y, torch.tanh(x), rtol=0, atol=3e-7)
    (grad,) = torch.autograd.grad(y.sum(), x)
    assert torch.allclose(grad, 1 - torch.tanh(x.detach()) ** 2, rtol=0, atol=1e-6)
