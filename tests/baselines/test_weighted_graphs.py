"""Weighted graphs: the laws read a_ij (and Eq. 35 its pinning gain g_i) from the observation.

The scenario's ``topology.adjacency`` runs the environment on a given weighted graph. Every
test here is on a graph whose weights are not 1 (the leader's links tripled, two follower links
halved), where a law that took every weight as 1 gives another closed loop: the matrix
exponential of the zero-delay loop, Eq. 16's steady offset ``-M^-1 d f tau`` and the exact
delay margin of the weighted graph each tell the difference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

import auv_formation_env as afe
from auv_formation_env.analysis import delay_margin
from auv_formation_env.baselines import make_policy
from auv_formation_env.task.scenario import get_scenario, load_toml, save_toml
from auv_formation_env.validation import InputError

#: The paper's graph with weights: follower i hears the leader (column 0) with g_i = 3, and the
#: links 2 - 4 carry 0.5. The leader hears no one (it is virtual). Directed, since row 0 is 0.
WEIGHTED = np.array([
    [0, 0, 0, 0, 0],
    [3, 0, 0, 1, 1],
    [3, 0, 0, 0, 0.5],
    [0, 1, 0, 0, 0],
    [0, 1, 0.5, 0, 0],
], dtype=float)
TOPOLOGY = {"kind": "adjacency", "adjacency": WEIGHTED.tolist()}
#: Eq. 35 with no model terms (the double integrator has none), at zero delay.
HETEROGENEOUS = {"gain": 0.0, "delayed_gain": 0.0, "state_delay": 0.0, "dt": 0.05}


def grounded(adjacency: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M, the followers' grounded Laplacian, and d, their in-degrees (the leader's weights in)."""
    degree = adjacency.sum(axis=1)
    return (np.diag(degree) - adjacency)[1:, 1:], degree[1:]


def law(name: str):
    return make_policy(name, 4, 1e6, **(HETEROGENEOUS if name == "paper-heterogeneous" else {}))


def formation_error(frame: dict) -> np.ndarray:
    return frame["followers"][:, 0:3] - frame["reference"][None, 0:3] - frame["offsets"]


def test_the_scenario_runs_the_given_weighted_graph_and_round_trips(tmp_path):
    scenario = get_scenario("paper-double-integrator", topology=TOPOLOGY)
    env = afe.parallel_env(scenario)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.episode_conditions()["topology"]["adjacency"], WEIGHTED)
    snapshot = env.snapshot
    for r, s, w in zip(snapshot.link_receivers[0], snapshot.link_senders[0],
                       snapshot.link_weights[0], strict=True):
        assert w == WEIGHTED[r, s]
    save_toml(scenario, tmp_path / "weighted.toml")
    assert load_toml(tmp_path / "weighted.toml") == scenario


@pytest.mark.parametrize(("topology", "fragment"), [
    ({"kind": "adjacency"}, "topology.adjacency: got (); allowed: an (n, n) table"),
    ({"kind": "ring", "adjacency": WEIGHTED.tolist()},
     "topology.adjacency: got a matrix with kind 'ring', which does not use it"),
    ({"kind": "adjacency", "adjacency": [[0, 1], [1, 0]]},
     "topology.adjacency: got 2 rows; allowed: 5, one per node"),
    ({"kind": "adjacency", "adjacency": "graph.csv"}, "topology.adjacency: got 'graph.csv'"),
    ({"kind": "adjacency", "adjacency": [[0, 1, 0], [1, 0]]}, "topology.adjacency: got "),
    ({"kind": "adjacency", "adjacency": (-WEIGHTED).tolist()},
     "topology.adjacency: negative weight"),
])
def test_a_bad_adjacency_names_the_field(topology, fragment):
    with pytest.raises(InputError) as info:
        get_scenario("paper-double-integrator", topology=topology)
    assert str(info.value).startswith(fragment) and "allowed:" in str(info.value)


@pytest.mark.parametrize("name", ["paper-consensus", "paper-consensus:symmetric", "predictor",
                                  "paper-heterogeneous"])
def test_zero_delay_on_a_weighted_graph_matches_the_matrix_exponential(name):
    """Sampled with zero-order hold, x_{k+1} = (Phi + Gamma K) x_k per axis, with the weighted
    M: Eq. 16, its symmetric form and the predictor (all one law at zero delay) have
    K = [-M, -gamma (I + M)]; Eq. 35 with c = k_position = 1, k_velocity = 2 has K = [-M, -2 M]
    (its damping is the coupling alone, the leader's slot weighted by g_i)."""
    env = afe.parallel_env("paper-double-integrator", record=True, delay={"kind": "none"},
                           max_acceleration=1e6, duration=20.0, topology=TOPOLOGY)
    policy = law(name)
    obs, _ = env.reset(seed=4)
    m, _ = grounded(WEIGHTED)
    n = len(m)
    a_ol = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    b_ol = np.vstack((np.zeros((n, n)), np.eye(n)))
    aug = expm(np.block([[a_ol, b_ol], [np.zeros((n, 3 * n))]]) * env.scenario.dt)
    phi, gamma_mat = aug[:2 * n, :2 * n], aug[:2 * n, 2 * n:]
    frame = env.history[0]
    z0 = np.concatenate((formation_error(frame), frame["followers"][:, 3:6]
                         - frame["reference"][None, 3:6]))
    closed = []
    for gain in (2.0, 2.0, 1.0):  # x, y: gamma; z: gamma_z
        damping = 2.0 * m if name == "paper-heterogeneous" else gain * (np.eye(n) + m)
        closed.append(phi + gamma_mat @ np.hstack((-m, -damping)))
    worst, memory = 0.0, None
    for step in range(1, 401):
        actions, memory = policy.predict(obs, state=memory)
        obs = env.step(actions)[0]
        error = formation_error(env.history[step])
        for axis, matrix in enumerate(closed):
            expected = np.linalg.matrix_power(matrix, step) @ z0[:, axis]
            worst = max(worst, np.max(np.abs(error[:, axis] - expected[:n])))
    assert worst < 1e-6, worst


def test_eq16_steady_offset_on_a_weighted_graph():
    """Moving at f with a constant delay tau, Eq. 16's steady state solves M e = -d f tau with
    the weighted M and d (unit weights would give another offset, 0.07 m away here)."""
    tau = 0.05
    env = afe.parallel_env("paper-double-integrator", record=True,
                           delay={"kind": "constant", "tau": tau}, max_acceleration=1e6,
                           duration=60.0, topology=TOPOLOGY)
    policy = law("paper-consensus")
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs = env.step(policy.predict(obs)[0])[0]
    error = formation_error(env.history[-1])
    m, d = grounded(WEIGHTED)
    expected = -np.linalg.solve(m, d) * 5.0 * tau  # f = 5 m/s north
    unit_m, unit_d = grounded((WEIGHTED > 0).astype(float))
    assert np.abs(expected + np.linalg.solve(unit_m, unit_d) * 5.0 * tau).max() > 0.05
    np.testing.assert_allclose(error[:, 0], expected, atol=1e-3)
    np.testing.assert_allclose(error[:, 1:], 0.0, atol=1e-3)


def velocity_growth(policy_name: str, tau: float, dt: float, duration: float) -> float:
    """Largest |v_i - f| over the last 2 s against that over 2-4 s, on the weighted graph in the
    unsaturated double-integrator scenario."""
    env = afe.parallel_env("paper-double-integrator", record=True,
                           delay={"kind": "constant", "tau": tau}, max_acceleration=1e6, dt=dt,
                           duration=duration, region_radius=1e9, topology=TOPOLOGY)
    policy = law(policy_name)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs = env.step(policy.predict(obs)[0])[0]
    t = np.array([frame["time"] for frame in env.history])
    deviation = np.array([np.abs(frame["followers"][:, 3:6] - frame["reference"][3:6]).max()
                          for frame in env.history])
    return deviation[t >= duration - 2].max() / deviation[(t >= 2) & (t < 4)].max()


@pytest.mark.slow
@pytest.mark.parametrize(("policy_name", "form"), [("paper-consensus", "eq16"),
                                                   ("paper-consensus:symmetric", "symmetric")])
def test_the_environment_decays_below_the_weighted_margin_and_grows_above(policy_name, form):
    """About 5 % each side of the weighted graph's exact margin (0.1176 s for Eq. 16, 0.1186 s
    symmetric; 0.152 s and 0.153 s with unit weights, so a law ignoring a_ij stays stable
    above). Whole ticks of 4 ms: the zero-order hold adds about dt / 2, 1.7 % of the margin."""
    margin = delay_margin(WEIGHTED, 2.0, form, "exact")
    unit = delay_margin((WEIGHTED > 0).astype(float), 2.0, form, "exact")
    dt = 0.004
    below = math.floor(0.96 * margin / dt) * dt
    above = math.ceil(1.04 * margin / dt) * dt
    assert 0.93 < below / margin < 0.96 and 1.04 <= above / margin < 1.07 and above < unit / 1.2
    assert velocity_growth(policy_name, below, dt, 10.0) < 0.6
    assert velocity_growth(policy_name, above, dt, 10.0) > 1.8
