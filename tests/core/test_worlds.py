"""Independent worlds: each world of a batch is its own episode, bit for bit the episode its seed
gives alone; worlds end and reset on their own; Gymnasium's seeding in every API form."""

import numpy as np
import pytest

import auv_formation_env as afe
from auv_formation_env.core.world import BatchedWorld
from auv_formation_env.task.observation import as_float32
from auv_formation_env.task.scenario import PRESETS, get_scenario

sb3 = pytest.importorskip("stable_baselines3")
from auv_formation_env.vector import make_vec_env  # noqa: E402


def short(preset):
    return {"duration": 0.5 if preset == "remus-hybrid" else 1.0}


@pytest.mark.parametrize("preset", list(PRESETS))
def test_vec_world_w_is_the_parallel_env_seeded_s_plus_w_over_two_episodes(preset):
    seed, worlds = 40, 3
    venv = make_vec_env(preset, n_envs=worlds, seed=seed, **short(preset))
    envs = [afe.parallel_env(preset, **short(preset)) for _ in range(worlds)]
    n = venv.n_agents
    venv.reset()
    observations = [env.reset(seed=seed + w)[0] for w, env in enumerate(envs)]
    rng = np.random.default_rng(0)
    ends = 0
    while ends < 2 * worlds:
        live = venv.world.observation  # float32, as the VecEnv writes it
        for w, env in enumerate(envs):
            expected = np.stack([observations[w][a] for a in env.possible_agents])
            np.testing.assert_array_equal(live[w], as_float32(expected))
            # and the float64 state and messages behind them, bit for bit
            mine, alone = venv.world.snapshot, env.world.snapshot
            for field in ("agent_position", "agent_velocity", "agent_attitude"):
                np.testing.assert_array_equal(getattr(mine, field)[w], getattr(alone, field)[0])
            links = alone.channel.content.shape[1]  # the batch pads to its widest world
            np.testing.assert_array_equal(mine.channel.content[w, :links],
                                          alone.channel.content[0])
        actions = rng.uniform(-1, 1, (worlds, n, 3)).astype(np.float32)
        _, rewards, dones, infos = venv.step(actions.reshape(-1, 3))
        for w, env in enumerate(envs):
            obs, reward, term, trunc, info = env.step(
                {a: actions[w, i] for i, a in enumerate(env.possible_agents)})
            np.testing.assert_array_equal(rewards[w * n:(w + 1) * n],
                                          np.float32([reward[a] for a in env.possible_agents]))
            done = any(term.values()) or any(trunc.values())
            assert bool(dones[w * n]) == done
            if done:
                ends += 1
                k = w * n
                np.testing.assert_array_equal(
                    infos[k]["terminal_observation"],
                    obs[env.possible_agents[0]].astype(np.float32))
                assert infos[k]["ended_by"] == info[env.possible_agents[0]]["ended_by"]
                obs, _ = env.reset()  # unseeded: the stream's next episode
            observations[w] = obs
    conditions = venv.episode_conditions()
    assert [c["seed"] for c in conditions] == [e.episode_conditions()["seed"] for e in envs]


def test_one_world_ends_and_the_others_keep_going():
    world = BatchedWorld(get_scenario("paper-homogeneous", region_radius=13.0), batch=8)
    world.reset(3)
    before = world.snapshot.agent_position.copy()
    result = world.step(np.zeros((8, 4, 3)))
    ended = result.terminated | result.truncated
    assert ended.any() and not ended.all()
    assert set(result.ended_by[ended]) == {"left_region"} and set(result.ended_by[~ended]) == {""}
    moved = world.snapshot.agent_position.copy()
    world.reset_worlds(np.nonzero(ended)[0], [100 + w for w in np.nonzero(ended)[0]])
    after = world.snapshot.agent_position
    np.testing.assert_array_equal(after[~ended], moved[~ended])  # untouched
    assert not np.array_equal(after[ended], before[ended])  # new episodes
    assert np.all(world.ticks[ended] == 0) and np.all(world.ticks[~ended] == 1)
    # the reset worlds are exactly their seeds' episodes run alone
    for w in np.nonzero(ended)[0]:
        alone = BatchedWorld(get_scenario("paper-homogeneous", region_radius=13.0), batch=1)
        np.testing.assert_array_equal(alone.reset([100 + int(w)])[0], world.observation[w])


def _parallel_trace(env, episodes=3, steps=5):
    out = []
    env.reset(seed=9)
    for _ in range(episodes):
        for _ in range(steps):
            obs = env.step({a: np.full(3, 0.1) for a in env.agents})[0]
            out.append(np.stack(list(obs.values())))
        env.reset()
    return np.array(out)


def test_unseeded_reset_is_reproducible_in_the_parallel_env():
    a = _parallel_trace(afe.parallel_env("paper-random-delay"))
    b = _parallel_trace(afe.parallel_env("paper-random-delay"))
    np.testing.assert_array_equal(a, b)
    env = afe.parallel_env("paper-random-delay")
    env.reset(seed=9)
    first = env.episode_conditions()["seed"]
    env.reset()
    assert env.episode_conditions()["seed"] != first


def test_unseeded_reset_is_reproducible_in_the_aec_env():
    def trace():
        env = afe.env("paper-random-delay")
        env.reset(seed=9)
        out = []
        for _ in range(3):
            for _ in range(8):
                out.append(env.observe(env.agent_selection).copy())
                env.step(np.full(3, 0.1, dtype=np.float32))
            env.reset()
        return np.array(out)

    np.testing.assert_array_equal(trace(), trace())


def test_unseeded_reset_is_reproducible_in_the_vec_env():
    def trace():
        venv = make_vec_env("paper-random-delay", n_envs=2, seed=5, duration=0.5)
        out = [venv.reset()]
        for _ in range(25):  # 10 steps per episode: two automatic resets, then a manual one
            out.append(venv.step(np.full((8, 3), 0.1))[0])
        out.append(venv.reset())
        return np.array(out), venv.episode_conditions()

    (a, ca), (b, cb) = trace(), trace()
    np.testing.assert_array_equal(a, b)
    assert ca == cb


@pytest.mark.parametrize("preset, key", [("paper-random-delay", "delay"),
                                         ("random-topology", "topology")])
def test_randomised_conditions_differ_across_worlds_and_follow_each_worlds_seed(preset, key):
    world = BatchedWorld(get_scenario(preset), batch=8)
    world.reset(20)
    conditions = world.episode_conditions()
    assert len({repr(c[key]) for c in conditions}) > 1
    for w, c in enumerate(conditions):
        alone = BatchedWorld(get_scenario(preset), batch=1)
        alone.reset([20 + w])
        assert alone.episode_conditions()[0] == c
        assert c["seed"] == 20 + w and set(c) >= {"seed", "topology", "delay", "loss"}
        assert {"kind", "adjacency"} <= set(c["topology"]) and "kind" in c["delay"]


def test_neighbour_slots_smaller_than_a_drawable_in_degree_is_refused():
    with pytest.raises(ValueError, match="neighbour_slots: got 2; allowed: at least"):
        BatchedWorld(get_scenario("random-topology", neighbour_slots=2))


@pytest.mark.parametrize("policy", ["paper-heterogeneous:symmetric", "random", "predictor"])
def test_batched_episodes_equal_single_runs_bit_for_bit_including_early_ends(policy):
    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.app.simulation import run_episode, run_episodes
    from auv_formation_env.environment import AUVFormationEnv

    preset = "paper-heterogeneous" if policy.startswith("paper-het") else "paper-random-delay"
    scenario = get_scenario(preset, duration=3.0, region_radius=13.0)
    seeds = [3, 4, 5, 6, 7, 8]

    def make():
        return resolve_policy(policy, scenario.neighbour_slots, scenario.max_acceleration,
                              scenario)

    batch = run_episodes(scenario, make(), seeds)
    alone = [run_episode(AUVFormationEnv(scenario), make(), s) for s in seeds]
    assert {e.ended_by for e in batch} == {"left_region", "horizon"}  # some end early
    for a, b in zip(batch, alone, strict=True):
        assert (a.ended_by, a.end_time, a.steps, a.end_detail) == (
            b.ended_by, b.end_time, b.steps, b.end_detail)
        for field in ("time", "leader", "followers", "reference", "offsets", "accelerations",
                      "formation_error", "min_separation", "rewards"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        assert a.conditions == b.conditions


def test_worlds_of_one_batch_can_hold_different_delays_and_graphs():
    base = get_scenario("paper-homogeneous", duration=2.0)
    variants = [base.with_overrides(delay={"kind": "constant", "tau": tau},
                                    topology={"kind": kind})
                for tau, kind in ((0.0, "ring"), (1.0, "star"), (0.5, "paper"))]
    world = BatchedWorld(base, batch=3, conditions=variants)
    world.reset([4, 5, 6])
    singles = [BatchedWorld(v, 1) for v in variants]
    for w, single in enumerate(singles):
        single.reset([4 + w])
    rng = np.random.default_rng(2)
    for _ in range(base.max_steps):
        actions = rng.uniform(-1, 1, (3, 4, 3))
        result = world.step(actions)
        for w, single in enumerate(singles):
            np.testing.assert_array_equal(result.observation[w],
                                          single.step(actions[w:w + 1]).observation[0])
    kinds = [c["topology"]["kind"] for c in world.episode_conditions()]
    assert kinds == ["ring", "star", "paper"]
    with pytest.raises(ValueError, match=r"conditions\[1\]: differs from the batch's scenario "
                                         "in dt"):
        BatchedWorld(base, batch=2, conditions=[base, base.with_overrides(dt=0.1)])


def test_batch_is_bounded_by_the_memory_its_worlds_hold():
    from auv_formation_env.core.world import BATCH_MEMORY_LIMIT, world_bytes
    from auv_formation_env.validation import InputError

    scenario = get_scenario("paper-homogeneous")
    most = BATCH_MEMORY_LIMIT // world_bytes(scenario)
    with pytest.raises(InputError, match=rf"batch \(n_envs\): got {most + 1}: .* allowed: at "
                                         rf"most {most} worlds"):
        BatchedWorld(scenario, batch=most + 1)
    # a longer delay bound keeps more channel history per world, so fewer worlds fit
    slow = get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": 20.0})
    assert world_bytes(slow) > world_bytes(scenario)
    with pytest.raises(InputError, match="batch"):
        BatchedWorld(slow, batch=BATCH_MEMORY_LIMIT // world_bytes(slow) + 1)


def test_the_batch_bound_can_be_raised_for_a_bigger_machine(monkeypatch):
    from auv_formation_env.core.world import BATCH_MEMORY_LIMIT, world_bytes
    from auv_formation_env.validation import InputError

    scenario = get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": 500.0},
                            duration=600.0)
    most = BATCH_MEMORY_LIMIT // world_bytes(scenario)
    monkeypatch.setenv("AUV_FORMATION_BATCH_GIB", "0.00390625")  # 4 MiB: not one such world
    with pytest.raises(InputError, match=r"at most 0 worlds \(0.00390625 GiB"):
        BatchedWorld(scenario, batch=1)
    monkeypatch.setenv("AUV_FORMATION_BATCH_GIB", "many")
    with pytest.raises(InputError, match="AUV_FORMATION_BATCH_GIB: got 'many'"):
        BatchedWorld(scenario, batch=1)
    monkeypatch.setenv("AUV_FORMATION_BATCH_GIB", "32")
    twice = 32 * 2**30 // world_bytes(scenario)
    assert twice >= 2 * most
    with pytest.raises(InputError, match=rf"at most {twice} worlds \(32 GiB"):
        BatchedWorld(scenario, batch=twice + 1)
