"""The ParallelEnv and its AEC form: PettingZoo conformance, determinism, stale-state
observations against the true history, and bad input."""

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import auv_formation_env as afe
from auv_formation_env.task.scenario import PRESETS

SHORT = {"duration": 3.0}
COMBINATIONS = [
    ("double_integrator", "acceleration"), ("double_integrator", "velocity"),
    ("kinematic", "acceleration"), ("kinematic", "velocity"),
    ("fossen6dof", "acceleration"), ("fossen6dof", "velocity"), ("fossen6dof", "actuator"),
    ("delayed_nonlinear", "acceleration"), ("delayed_nonlinear", "velocity"),
]


def small(model, level, **extra):
    return dict(model=model, action_level=level, initial_speed=1.5 if model == "fossen6dof"
                else 5.0, initial_depth=10.0, **SHORT, **extra)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_parallel_api_for_every_preset(preset):
    cycles = 20 if preset == "remus-hybrid" else 60
    parallel_api_test(afe.parallel_env(preset, duration=4.0), num_cycles=cycles)


@pytest.mark.parametrize("model, level", COMBINATIONS)
def test_parallel_and_aec_api_for_every_model_and_action_level(model, level):
    parallel_api_test(afe.parallel_env("paper-homogeneous", **small(model, level)),
                      num_cycles=40)
    with pytest.warns(UserWarning):  # PettingZoo warns about unbounded observation spaces
        api_test(afe.env("paper-homogeneous", **small(model, level)), num_cycles=20)


def test_aec_api_for_presets():
    for preset in ("paper-homogeneous", "random-topology"):
        with pytest.warns(UserWarning):
            api_test(afe.env(preset, duration=4.0), num_cycles=30)


def test_pettingzoo_seed_test():
    parallel_seed_test(lambda: afe.parallel_env("paper-random-delay", duration=4.0))


def rollout(preset, seed, steps=None, **overrides):
    """Whole episode with seeded random actions; returns everything that came out."""
    env = afe.parallel_env(preset, **overrides)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed + 1000)
    out = [obs]
    while env.agents and (steps is None or len(out) <= steps):
        actions = {a: rng.uniform(-1, 1, 3) for a in env.agents}
        out.append(env.step(actions))
    return out


def digest(episode) -> str:
    h = hashlib.sha256()
    for item in episode:
        for part in item if isinstance(item, tuple) else (item,):
            for key in sorted(part):
                value = part[key]
                if isinstance(value, dict):
                    h.update(json.dumps(value, sort_keys=True).encode())
                else:
                    h.update(np.asarray(value, dtype=float).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("preset", ["paper-random-delay", "random-topology"])
def test_whole_episode_is_deterministic_and_seed_dependent(preset):
    a = digest(rollout(preset, 7, duration=6.0))
    b = digest(rollout(preset, 7, duration=6.0))
    c = digest(rollout(preset, 8, duration=6.0))
    assert a == b and a != c


def test_whole_episode_is_the_same_in_another_process():
    code = ("import sys; sys.path.insert(0, 'tests'); from test_env import rollout, digest; "
            "print(digest(rollout('paper-random-delay', 3, duration=6.0)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == digest(rollout("paper-random-delay", 3, duration=6.0))


def test_consecutive_observations_do_not_share_memory():
    env = afe.parallel_env("paper-homogeneous")
    first, _ = env.reset(seed=0)
    second = env.step({a: np.zeros(3) for a in env.agents})[0]
    for agent in env.possible_agents:
        assert not np.shares_memory(first[agent], second[agent])
    assert not np.shares_memory(second["follower_0"], second["follower_1"])


def neighbour_truth(env, history_index):
    frame = env.history[history_index]
    return np.concatenate((frame["leader"][None], frame["followers"]), axis=0)


@pytest.mark.parametrize("model", ["double_integrator", "kinematic", "fossen6dof",
                                   "delayed_nonlinear"])
def test_zero_delay_neighbour_fields_equal_the_true_current_states(model):
    env = afe.parallel_env("paper-homogeneous", **small(model, "acceleration"),
                           delay={"kind": "none"}, record=True)
    obs, _ = env.reset(seed=1)
    for _ in range(10):
        obs = env.step({a: 0.3 * np.ones(3) for a in env.agents})[0]
    truth = neighbour_truth(env, -1)
    for i, agent in enumerate(env.possible_agents):
        f = env.layout.decode(obs[agent])
        for k, sender in enumerate(env.slot_senders()[i]):
            if sender < 0:
                continue
            assert f["valid"][k] == 1 and f["age"][k] == 0
            np.testing.assert_allclose(f["relative_position"][k],
                                       truth[sender, 0:3] - truth[i + 1, 0:3], atol=1e-9)
            np.testing.assert_allclose(f["velocity"][k], truth[sender, 3:6], atol=1e-9)


@pytest.mark.parametrize("delay", [0.5, 0.23])
def test_constant_delay_neighbour_fields_are_the_true_states_d_seconds_ago(delay):
    env = afe.parallel_env("paper-homogeneous", delay={"kind": "constant", "tau": delay},
                           record=True)
    obs, _ = env.reset(seed=2)
    lag = int(np.ceil(delay / env.scenario.dt - 1e-9))
    rng = np.random.default_rng(0)
    for step in range(1, 40):
        obs = env.step({a: rng.uniform(-1, 1, 3) for a in env.agents})[0]
        now, then = neighbour_truth(env, step), (neighbour_truth(env, step - lag)
                                                 if step >= lag else None)
        for i, agent in enumerate(env.possible_agents):
            f = env.layout.decode(obs[agent])
            for k, sender in enumerate(env.slot_senders()[i]):
                if sender < 0:
                    continue
                if then is None:
                    assert f["valid"][k] == 0
                    continue
                assert f["age"][k] == pytest.approx(lag * env.scenario.dt)
                np.testing.assert_allclose(f["relative_position"][k],
                                           then[sender, 0:3] - now[i + 1, 0:3], atol=1e-9)
                np.testing.assert_allclose(f["velocity"][k], then[sender, 3:6], atol=1e-9)
                np.testing.assert_allclose(f["own_velocity_at_send"][k], then[i + 1, 3:6],
                                           atol=1e-9)


def test_state_is_the_global_true_state():
    env = afe.parallel_env("paper-homogeneous", record=True)
    env.reset(seed=0)
    env.step({a: np.zeros(3) for a in env.agents})
    state = env.state()
    assert state.shape == env.state_space.shape
    frame = env.history[-1]
    np.testing.assert_allclose(state[1:7], frame["leader"])
    np.testing.assert_allclose(state[10:16], frame["followers"][0])


def test_infos_carry_reward_terms_that_sum_to_the_reward():
    env = afe.parallel_env("paper-homogeneous")
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({a: np.full(3, 0.5) for a in env.agents})
    for agent, info in infos.items():
        terms = sum(v for k, v in info.items() if k.startswith("reward_"))
        assert terms == pytest.approx(rewards[agent])
        assert info["formation_error"] >= 0 and info["min_separation"] > 0


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_each_reward_info_is_its_own_term(backend):
    """Every reward_<term> and metric in the infos is that term of that agent, computed apart
    by the reference's functions from the snapshot (a swap of two terms goes red)."""
    pytest.importorskip("numba")
    from auv_formation_env.core.task import TERMS
    from auv_formation_env.task.reward import step_metrics
    from auv_formation_env.task.terms import reward_terms

    env = afe.parallel_env("paper-homogeneous", backend=backend, collision_distance=6.0,
                           terminate_on_collision=False)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    s = env.scenario
    for _ in range(5):
        actions = rng.uniform(-1, 1, (len(env.agents), 3))
        infos = env.step(dict(zip(env.agents, actions, strict=True)))[-1]
        metrics = step_metrics(env.snapshot, env.world.agent_nodes)
        _, terms = reward_terms(metrics, actions[None], s)
        for i, agent in enumerate(env.agents):
            for t in TERMS:
                assert infos[agent][f"reward_{t}"] == terms[t][0, i], (agent, t)
            assert infos[agent]["formation_error"] == metrics.formation_error[0, i]
            assert infos[agent]["min_separation"] == metrics.min_separation[0, i]


def test_a_defaultdict_of_actions_is_not_filled_in():
    from collections import defaultdict

    env = afe.parallel_env("paper-homogeneous")
    env.reset(seed=0)
    actions = defaultdict(lambda: np.zeros(3), {env.agents[0]: np.zeros(3)})
    with pytest.raises(ValueError, match="missing for follower_1"):
        env.step(actions)
    assert list(actions) == [env.agents[0]]  # the caller's dict is left as it was


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_copied_snapshot_is_kept_while_the_live_one_moves_on(backend):
    pytest.importorskip("numba")
    env = afe.parallel_env("paper-homogeneous", backend=backend)
    env.reset(seed=0)
    env.step({a: np.ones(3) for a in env.agents})
    kept = env.snapshot.copy()
    frozen = {k: np.array(v, copy=True) for k, v in vars(kept).items() if k != "channel"}
    content = kept.channel.content.copy()
    env.step({a: -np.ones(3) for a in env.agents})
    for name, value in frozen.items():
        np.testing.assert_array_equal(getattr(kept, name), value, err_msg=name)
    np.testing.assert_array_equal(kept.channel.content, content)
    assert not np.array_equal(env.snapshot.agent_position, kept.agent_position)


def test_info_keys_are_every_term_then_the_metrics_at_reset_and_at_every_step():
    from auv_formation_env.core.task import TERMS

    expected = [f"reward_{t}" for t in TERMS] + [
        "formation_error", "min_separation", "collision", "steps", "ended_by", "end_time",
        "collision_pair", "final_ended_by", "final_end_time", "final_steps",
        "final_formation_error"]
    env = afe.parallel_env("paper-homogeneous", duration=0.2)
    _, infos = env.reset(seed=0)
    seen = [infos]
    while env.agents:
        seen.append(env.step({a: np.full(3, 0.5) for a in env.agents})[-1])
    for infos in seen:
        for info in infos.values():
            assert list(info) == expected
            assert all(isinstance(v, (int, float, bool)) for k, v in info.items()
                       if k != "collision_pair")
            assert isinstance(info["collision_pair"], list)
        pairs = [info["collision_pair"] for info in infos.values()]
        assert len({id(p) for p in pairs}) == len(pairs)  # each agent's own list


def test_truncation_at_the_horizon_and_not_termination():
    env = afe.parallel_env("paper-homogeneous", duration=1.0)
    env.reset(seed=0)
    steps, result = 0, None
    while env.agents:
        result = env.step({a: np.zeros(3) for a in env.agents})
        steps += 1
    assert steps == 20
    assert all(result[3].values()) and not any(result[2].values())


def test_nan_action_names_the_agent_and_out_of_range_is_clipped():
    env = afe.parallel_env("paper-homogeneous")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="follower_2"):
        env.step({a: (np.array([np.nan, 0, 0]) if a == "follower_2" else np.zeros(3))
                  for a in env.agents})
    big = afe.parallel_env("paper-homogeneous")
    unit = afe.parallel_env("paper-homogeneous")
    big.reset(seed=4)
    unit.reset(seed=4)
    ob = big.step({a: np.array([7.0, -9.0, 0.5]) for a in big.agents})[0]
    ou = unit.step({a: np.array([1.0, -1.0, 0.5]) for a in unit.agents})[0]
    for agent in ob:
        np.testing.assert_array_equal(ob[agent], ou[agent])


def test_importing_the_environment_does_not_import_matplotlib():
    code = ("import sys, auv_formation_env as a; e = a.parallel_env(); e.reset(seed=0); "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("model", ["kinematic", "fossen6dof", "delayed_nonlinear"])
def test_leader_as_an_agent(model):
    kwargs = small(model, "acceleration", leader="agent", delay={"kind": "none"})
    parallel_api_test(afe.parallel_env("paper-homogeneous", **kwargs), num_cycles=30)
    env = afe.parallel_env("paper-homogeneous", **kwargs, record=True)
    obs, _ = env.reset(seed=0)
    assert env.possible_agents[0] == "leader" and len(env.possible_agents) == 5
    obs, _, _, _, infos = env.step({a: np.zeros(3) for a in env.agents})
    frame = env.history[-1]
    assert infos["leader"]["formation_error"] == pytest.approx(
        np.linalg.norm(frame["leader"][0:3] - frame["reference"][0:3]))
    # The leader hears followers 1 and 2 in the paper's undirected graph, with zero delay.
    f = env.layout.decode(obs["leader"])
    truth = neighbour_truth(env, -1)
    for k, sender in enumerate((1, 2)):
        np.testing.assert_allclose(f["relative_position"][k], truth[sender, 0:3] - truth[0, 0:3],
                                   atol=1e-9)
    assert env.state().shape == (10 + 9 * 5,)


def test_slot_fields_come_from_the_message_not_from_the_current_state():
    """Proximity links with a 1 s delay: a slot is all zeros until a message arrives; then every
    field is what the message carried at its send time (the link's weight then, not now), even
    while the link is out of range now."""
    env = afe.parallel_env("paper-homogeneous", topology={"kind": "proximity",
                                                          "comm_range": 15.0},
                           delay={"kind": "constant", "tau": 1.0}, neighbour_slots=4,
                           follower_spread=10.0, duration=8.0, record=True)
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(1)
    dt, stale_while_down, empty_while_up = env.scenario.dt, 0, 0
    for step in range(1, 160):
        obs = env.step({a: rng.uniform(-1, 1, 3) for a in env.agents})[0]
        now = neighbour_truth(env, step)
        for i, agent in enumerate(env.possible_agents):
            f = env.layout.decode(obs[agent])
            for k, sender in enumerate(env.slot_senders()[i]):
                up_now = np.linalg.norm(now[sender, 0:3] - now[i + 1, 0:3]) <= 15.0
                if not f["valid"][k]:
                    slot = obs[agent][env.layout.own_size + k * env.layout.slot_size:][
                        :env.layout.slot_size]
                    assert not slot.any()
                    empty_while_up += up_now
                    continue
                sent = step - round(f["age"][k] / dt)
                then = neighbour_truth(env, sent)
                np.testing.assert_allclose(f["relative_position"][k] + now[i + 1, 0:3],
                                           then[sender, 0:3], atol=1e-9)
                assert np.linalg.norm(then[sender, 0:3] - then[i + 1, 0:3]) <= 15.0
                assert f["weight"][k] == 1.0
                stale_while_down += not up_now
    assert stale_while_down > 0 and empty_while_up > 0
