"""The baselines: the paper's law against closed-form solutions, observation-only operation,
and formation keeping through the environment's API."""

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

import auv_formation_env as afe
from auv_formation_env.baselines import make_policy, scripted
from auv_formation_env.comms.generators import paper

#: Model knowledge of the heterogeneous law in the tests that build policies by name.
KNOWLEDGE = {"paper-heterogeneous": {"gain": -0.3, "delayed_gain": 0.2,
                                     "state_delay": (0.05, 0.10, 0.15, 0.20), "dt": 0.05}}
KNOWLEDGE["paper-heterogeneous:symmetric"] = KNOWLEDGE["paper-heterogeneous"]


def run_episode(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    errors = []
    memory = None
    while env.agents:
        actions, memory = policy.predict(obs, state=memory)
        obs, _, _, _, infos = env.step(actions)
        errors.append([infos[a]["formation_error"] for a in env.possible_agents])
    return np.array(errors)


def grounded_laplacian():
    lap = paper().laplacian
    return lap[1:, 1:], paper().degree[1:]


def test_zero_delay_double_integrator_matches_the_matrix_exponential():
    """Eq. 16 with tau = 0 on Eq. 15, sampled with zero-order hold: x_{k+1} = (Phi + Gamma K) x_k,
    Phi and Gamma from the matrix exponential of the augmented open loop."""
    env = afe.parallel_env("paper-double-integrator", record=True, delay={"kind": "none"},
                           max_acceleration=1e6, duration=20.0)
    policy = make_policy("paper-consensus", env.scenario.neighbour_slots, 1e6)
    obs, _ = env.reset(seed=4)
    dt = env.scenario.dt
    m, _ = grounded_laplacian()
    n = len(m)
    a_ol = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    b_ol = np.vstack((np.zeros((n, n)), np.eye(n)))
    aug = expm(np.block([[a_ol, b_ol], [np.zeros((n, 3 * n))]]) * dt)
    phi, gamma_mat = aug[:2 * n, :2 * n], aug[:2 * n, 2 * n:]
    frame = env.history[0]
    ref = frame["reference"]
    error0 = frame["followers"][:, 0:3] - ref[None, 0:3] - frame["offsets"]
    rate0 = frame["followers"][:, 3:6] - ref[None, 3:6]
    closed = {}
    for axis, gain in enumerate((2.0, 2.0, 1.0)):
        k = np.hstack((-m, -gain * (np.eye(n) + m)))
        closed[axis] = (phi + gamma_mat @ k, np.concatenate((error0[:, axis], rate0[:, axis])))
    worst = 0.0
    for step in range(1, 401):
        actions, _ = policy.predict(obs)
        obs = env.step(actions)[0]
        frame = env.history[step]
        error = frame["followers"][:, 0:3] - frame["reference"][None, 0:3] - frame["offsets"]
        for axis, (matrix, z0) in closed.items():
            expected = np.linalg.matrix_power(matrix, step) @ z0
            worst = max(worst, np.max(np.abs(error[:, axis] - expected[:n])))
    assert worst < 1e-6, worst


@pytest.mark.parametrize("tau", [0.05, 0.1])
def test_eq16_as_printed_keeps_a_steady_offset_proportional_to_the_delay(tau):
    """Eq. 16 compares x_i(t) with x_j(t - tau): moving at f, the steady state solves
    M e = -d f tau (M the followers' grounded Laplacian, d their in-degrees), so the formation is
    offset along the path by -M^-1 d f tau. This is the paper's §4.1 observation that the
    followers "cannot keep a horizontal line with the leader"."""
    env = afe.parallel_env("paper-double-integrator", record=True,
                           delay={"kind": "constant", "tau": tau},
                           max_acceleration=1e6, duration=60.0)
    policy = make_policy("paper-consensus", env.scenario.neighbour_slots, 1e6)
    run_episode(env, policy)
    frame = env.history[-1]
    error = frame["followers"][:, 0:3] - frame["reference"][None, 0:3] - frame["offsets"]
    m, d = grounded_laplacian()
    expected_north = -np.linalg.solve(m, d) * 5.0 * tau  # f = 5 m/s north
    np.testing.assert_allclose(error[:, 0], expected_north, atol=1e-3)
    np.testing.assert_allclose(error[:, 1:], 0.0, atol=1e-3)


@pytest.mark.parametrize("name, tau, limit_s, tolerance", [
    ("paper-consensus", 0.0, 30.0, 0.1),
    ("paper-consensus:symmetric", 0.2, 45.0, 0.1),
    ("predictor", 0.5, 30.0, 0.1),
])
def test_paper_homogeneous_formation_forms_within_a_stated_time(name, tau, limit_s, tolerance):
    # The paper-exact model: under the default 30 deg/s yaw-rate limit the symmetric form at
    # 0.2 s holds 0.16 m, not 0.1 m (README, Vehicle models).
    env = afe.parallel_env("paper-homogeneous", record=True,
                           delay={"kind": "constant", "tau": tau}, limits="none")
    policy = make_policy(name, env.scenario.neighbour_slots, env.scenario.max_acceleration)
    errors = run_episode(env, policy, seed=1)
    after = int(limit_s / env.scenario.dt)
    assert errors[after:].max() < tolerance


def test_policies_read_only_their_observations(tmp_path):
    env = afe.parallel_env("paper-random-delay", record=True)
    obs, _ = env.reset(seed=5)
    records = []
    policies = {name: make_policy(name, env.scenario.neighbour_slots,
                                  **KNOWLEDGE.get(name, {})) for name in scripted()}
    actions = {name: [] for name in scripted()}
    memory = dict.fromkeys(scripted())
    for _ in range(30):
        batch = np.stack([obs[a] for a in env.agents])
        records.append(batch)
        for name, policy in policies.items():
            action, memory[name] = policy.predict(batch, memory[name])
            actions[name].append(action)
        obs = env.step(make_policy("paper-consensus", env.scenario.neighbour_slots)
                       .predict(obs)[0])[0]
    np.save(tmp_path / "obs.npy", np.array(records))
    code = (
        "import sys, json, numpy as np\n"
        "from auv_formation_env.baselines import make_policy, scripted\n"
        f"obs = np.load({str(tmp_path / 'obs.npy')!r}); out = {{}}; knowledge = {KNOWLEDGE!r}\n"
        "for name in scripted():\n"
        "    p = make_policy(name, 4, **knowledge.get(name, {})); out[name] = []; m = None\n"
        "    for o in obs:\n"
        "        a, m = p.predict(o, m); out[name].append(a.tolist())\n"
        "out['loaded'] = [m for m in ('pettingzoo', 'auv_formation_env.core.world', "
        "'auv_formation_env.environment') if m in sys.modules]\n"
        "print(json.dumps(out))"
    )
    result = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                       text=True, check=True).stdout)
    assert result.pop("loaded") == []
    for name in scripted():
        np.testing.assert_array_equal(np.array(result[name], dtype=np.float32),
                                      np.array(actions[name]))


def test_predict_shapes_and_registry_errors():
    policy = make_policy("paper-consensus", 4)
    obs = np.zeros(policy.layout.size)
    assert policy.predict(obs)[0].shape == (3,)
    assert policy.predict(np.zeros((2, 5, policy.layout.size)))[0].shape == (2, 5, 3)
    assert policy.predict({"a": obs, "b": obs})[0].keys() == {"a", "b"}
    with pytest.raises(ValueError, match="allowed: paper-consensus"):
        make_policy("mpc", 4)
    with pytest.raises(ValueError, match="gamma"):
        make_policy("paper-consensus", 4, gamma=0.0)


def test_simulate_command_writes_files_and_metrics(tmp_path, capsys):
    from auv_formation_env.app.cli import main

    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "paper-homogeneous", "--policy", "predictor",
                 "--delay", "0.5", "--duration", "40", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("final_formation_error", "max_formation_error", "settling_time", "converged",
                "control_energy", "min_separation", "threshold_m"):
        assert key in result
    assert result["converged"] is True and result["settling_time"] < 30
    for name in ("trajectories.csv", "metrics.json", "top_view.png", "view_3d.png",
                 "states.png", "formation_error.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "metrics.json").read_text())["policy"] == "predictor"
    for bad, fragment in ((["--policy", "mpc"], "allowed: paper-consensus"),
                          (["--scenario", "nope"], "allowed: paper-homogeneous"),
                          (["--delay", "-1"], ">= 0")):
        assert main(["simulate", *bad]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1


def test_reproduce_writes_a_table_and_figures(tmp_path):
    from auv_formation_env.app.reproduce import RUNS, reproduce

    rows = reproduce(tmp_path, runs=RUNS[:2], duration=10.0)
    table = (tmp_path / "reproduction.md").read_text()
    assert RUNS[0][0] in table and "Exact delay margins" in table
    assert "| horizon at 10 s (200 steps) |" in table  # how and when each run ended
    assert (tmp_path / "run1" / "states.png").exists()
    assert rows[1]["final_formation_error"] < rows[0]["final_formation_error"]  # tau 0 vs 0.5


def test_heterogeneous_kinematic_group_forms_well_inside_the_margin():
    # dt = 0.01 s so that tau = 0.02 s is two ticks (at the presets' 0.05 s it rounds up to one).
    env = afe.parallel_env("heterogeneous-kinematic", record=True,
                           delay={"kind": "constant", "tau": 0.02},
                           dt=0.01, duration=40.0)
    policy = make_policy("paper-consensus", env.scenario.neighbour_slots,
                         env.scenario.max_acceleration)
    errors = run_episode(env, policy, seed=2).mean(axis=1)
    assert errors[int(30 / env.scenario.dt):].max() < 1.0  # the offset -M^-1 d f tau is ~0.46 m


def heterogeneous_errors(name, tau, **overrides):
    from auv_formation_env.app.policies import resolve_policy

    env = afe.parallel_env("paper-heterogeneous", record=True,
                           delay={"kind": "constant", "tau": tau},
                           duration=30.0, **overrides)
    s = env.scenario
    policy = resolve_policy(name, s.neighbour_slots, s.max_acceleration, s)
    return run_episode(env, policy, seed=0).mean(axis=1), s.dt


@pytest.mark.parametrize("name, tau", [("paper-heterogeneous", 0.0),
                                       ("paper-heterogeneous:symmetric", 0.1)])
def test_paper_heterogeneous_law_forms_the_eq29_group_within_10_s(name, tau):
    """Eq. 35-36 on the Eq. 29 vehicles: below 1 m from 10 s on. What is left (0.88 m) is the
    lag the printed law leaves, since it does not cancel the damping -C_i v at 5 m/s."""
    errors, dt = heterogeneous_errors(name, tau)
    assert errors[int(10 / dt):].max() < 1.0
    assert errors[-1] > 0.5


@pytest.mark.slow
def test_paper_heterogeneous_as_printed_lags_in_proportion_to_the_delay():
    """Own current position against delayed neighbours: a steady offset growing with f tau."""
    finals = [heterogeneous_errors("paper-heterogeneous", tau, dt=0.01)[0][-1]
              for tau in (0.0, 0.02, 0.04)]
    assert finals[0] < 1.0 and np.all(np.diff(finals) > 0.2)


def test_paper_heterogeneous_memory_and_episode_start():
    policy = make_policy("paper-heterogeneous", 4, gain=-0.3, delayed_gain=0.2,
                         state_delay=0.1, dt=0.05)
    layout = policy.layout
    obs = np.zeros((2, layout.size))
    velocities = []
    memory = None
    for k in range(4):
        v = np.array([[1.0 + k, 0.0, 0.0], [0.0, -k, 0.0]])
        obs[:, layout.own["own_velocity"]] = v
        velocities.append(v)
        actions, memory = policy.predict(obs, memory)
    from auv_formation_env.dynamics.delayed_nonlinear import nonlinearity
    expected = -(-0.3 * nonlinearity(velocities[-1]) + 0.2 * nonlinearity(velocities[-3])) / 2.0
    np.testing.assert_allclose(actions, expected, rtol=1e-6)
    _, fresh = policy.predict(obs, memory, episode_start=np.array([True, False]))
    np.testing.assert_array_equal(fresh[0], np.broadcast_to(velocities[-1][0], (3, 3)))
    np.testing.assert_array_equal(fresh[1, 1:], memory[1, :2])
    with pytest.raises(ValueError, match="state: got shape"):
        policy.predict(obs[:1], memory)


def test_paper_heterogeneous_cancels_each_vehicles_own_state_delay():
    """Eq. 36's B phi(x_i(t - tau_i)) with each agent's own tau_i (rows: agents in order,
    repeated per world), interpolated between control steps where tau_i / dt is fractional."""
    from auv_formation_env.dynamics.delayed_nonlinear import nonlinearity

    delays = (0.05, 0.10, 0.15, 0.20)
    for dt in (0.05, 0.04):  # lags 1, 2, 3, 4 steps; then 1.25, 2.5, 3.75, 5
        policy = make_policy("paper-heterogeneous", 4, max_acceleration=1.0, gain=-0.3,
                             delayed_gain=0.2, state_delay=delays, dt=dt)
        layout = policy.layout
        obs = np.zeros((8, layout.size))  # two worlds of four agents
        rows = np.arange(8)
        history, memory = [], None
        for k in range(7):
            v = np.stack([0.1 * (k + 1) ** 2 + 0.3 * rows, -0.05 * k * rows, 0.0 * rows], axis=1)
            obs[:, layout.own["own_velocity"]] = v
            history.insert(0, v)
            actions, memory = policy.predict(obs, memory)
        lags = np.tile(np.array(delays) / dt, 2)
        below = np.floor(lags + 1e-9).astype(int)
        frac = (lags - below)[:, None]
        past = np.stack(history)  # (steps, rows, 3), newest first
        delayed = (1 - frac) * past[below, rows] + frac * past[np.minimum(below + 1, 6), rows]
        expected = 0.3 * nonlinearity(history[0]) - 0.2 * nonlinearity(delayed)
        np.testing.assert_allclose(actions, np.clip(expected, -1, 1), rtol=1e-6, atol=1e-7)
    with pytest.raises(ValueError, match="multiple of the 4 agents"):
        policy.predict(obs[:3])


def test_model_knowledge_gives_each_agent_its_own_state_delay():
    from auv_formation_env.app.policies import model_knowledge
    from auv_formation_env.task.scenario import get_scenario

    knowledge = model_knowledge(get_scenario("paper-heterogeneous"))
    assert knowledge["state_delay"] == (0.05, 0.10, 0.15, 0.20)
    assert knowledge["gain"] == -0.3 and knowledge["delayed_gain"] == 0.2
    lead = model_knowledge(get_scenario("paper-heterogeneous", leader="agent"))
    assert lead["state_delay"] == (0.05, 0.05, 0.10, 0.15, 0.20)  # the leader has follower 0's
    assert model_knowledge(get_scenario("paper-homogeneous"))["state_delay"] == 0.0
    with pytest.raises(ValueError, match="state_delay"):
        make_policy("paper-heterogeneous", 4, state_delay=(0.1, -1.0))


@pytest.mark.parametrize("name, overrides, after_s, limit_m", [
    ("predictor", {}, 60.0, 1.5),  # the preset: acoustic delays, 10 % loss, TDMA every 2 s
    ("paper-consensus:symmetric", {"period": None, "phase": "none"}, 30.0, 1.5),
])
def test_remus_hybrid_6dof_fleet_forms_with_the_composed_law(name, overrides, after_s, limit_m):
    env = afe.parallel_env("remus-hybrid", record=True, duration=120.0, **overrides)
    policy = make_policy(name, env.scenario.neighbour_slots, env.scenario.max_acceleration)
    errors = run_episode(env, policy, seed=0).mean(axis=1)
    assert errors[int(after_s / env.scenario.dt):].max() < limit_m


def resolved_errors(preset, name, seed=0, **overrides):
    from auv_formation_env.app.policies import resolve_policy

    env = afe.parallel_env(preset, **overrides)
    s = env.scenario
    policy = resolve_policy(name, s.neighbour_slots, s.max_acceleration, s)
    return run_episode(env, policy, seed=seed).mean(axis=1), s.dt


def test_composed_velocity_level_equals_the_acceleration_level_on_the_double_integrator():
    """v + a T through the environment's velocity tracking gives back a exactly (up to the
    float32 actions)."""
    delay = {"kind": "constant", "tau": 0.1}
    at_acceleration, _ = resolved_errors("paper-double-integrator", "paper-consensus",
                                         delay=delay, duration=20.0)
    at_velocity, _ = resolved_errors("paper-double-integrator", "paper-consensus",
                                     delay=delay, duration=20.0, action_level="velocity")
    np.testing.assert_allclose(at_velocity, at_acceleration, atol=1e-4)


@pytest.mark.parametrize("preset, name, tau, after_s, limit_m", [
    ("paper-homogeneous", "predictor", 0.5, 30.0, 0.1),  # Eq. 11 through the heading loop
    ("paper-heterogeneous", "paper-heterogeneous", 0.0, 10.0, 1.0),  # Eq. 29
])
def test_composed_velocity_level_forms_the_formation(preset, name, tau, after_s, limit_m):
    errors, dt = resolved_errors(preset, name, seed=1, action_level="velocity",
                                 delay={"kind": "constant", "tau": tau})
    assert errors[int(after_s / dt):].max() < limit_m


@pytest.fixture(scope="module")
def remus_hybrid_at_acceleration_level():
    """The predictor on remus-hybrid for 120 s at the acceleration level, the run both composed
    levels are held to (built once for the two; read-only)."""
    errors, dt = resolved_errors("remus-hybrid", "predictor", duration=120.0)
    errors.flags.writeable = False
    return errors, dt


@pytest.mark.slow
@pytest.mark.xdist_group("remus_hybrid_at_acceleration_level")  # one worker builds the fixture
@pytest.mark.parametrize("level", ["velocity", "actuator"])
def test_remus_hybrid_composed_at_the_velocity_and_actuator_levels(
        level, remus_hybrid_at_acceleration_level):
    """The same law through the environment's set-point map and autopilot, run policy-side
    from the observation: within 1.5 m from 60 s on, and within 5 cm of the acceleration-level
    run throughout."""
    reference, dt = remus_hybrid_at_acceleration_level
    errors, _ = resolved_errors("remus-hybrid", "predictor", duration=120.0, action_level=level)
    assert errors[int(60 / dt):].max() < 1.5
    assert np.abs(errors - reference).max() < 0.05


def test_composed_policy_keeps_autopilot_integrators_per_row():
    from auv_formation_env.app.policies import resolve_policy

    env = afe.parallel_env("remus-hybrid", record=True, action_level="actuator")
    s = env.scenario
    policy = resolve_policy("predictor", s.neighbour_slots, s.max_acceleration, s)
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(50):
        actions, state = policy.predict(obs, state)
        obs = env.step(actions)[0]
    batch = np.stack([obs[a] for a in env.agents])
    integrators = state[1]
    assert integrators.shape == (s.n_followers, 3) and np.any(integrators != 0)
    restart = np.zeros(s.n_followers, dtype=bool)
    restart[3] = True
    _, fresh = policy.predict(batch, state, episode_start=restart)
    once = policy.predict(batch, (None, np.where(restart[:, None], 0.0, integrators)))[1][1]
    np.testing.assert_array_equal(fresh[1], once)
    with pytest.raises(ValueError, match="multiple of the 48 agents"):
        policy.predict(batch[:5])
