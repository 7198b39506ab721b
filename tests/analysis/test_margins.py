"""Delay margins: Theorem 1 against an independent root check, the closed forms against the
frequency sweep, both loops (the environment's, with the leader exact, and the paper's) and both
forms against simulation of the delay equation, the environment itself against the margin of the
loop it simulates, and the command line. (tests/comms/test_delay_golden.py checks the margins
against an independent Chebyshev discretisation.)"""

import cmath
import json
import math
import time

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import auv_formation_env as afe
from auv_formation_env.analysis import (
    closed_loop,
    delay_margin,
    exact_margin_sweep,
    factor_margin,
    margins,
    simulate_growth,
    symmetric_factor_margin,
    theorem1_bound,
)
from auv_formation_env.app.cli import main
from auv_formation_env.baselines import make_policy
from auv_formation_env.comms import generators as gen

GRAPHS = {"paper": gen.paper(), "ring5": gen.ring(5), "star5": gen.star(5), "line4": gen.line(4)}
LEADERS = ("exact", "node")


def laplacian_of(adjacency, leader):
    a = np.asarray(adjacency, dtype=float)
    lap = np.diag(a.sum(axis=1)) - a
    return lap[1:, 1:] if leader == "exact" else lap


@pytest.mark.parametrize("lam", [0.38, 0.83, 2.0, 4.48, 10.0])
@pytest.mark.parametrize("gamma", [0.5, 2.0, 5.0])
def test_theorem1_bound_puts_a_root_on_the_imaginary_axis(lam, gamma):
    """At tau = Eq. 18, s = j omega0 must solve s^2 + e^{-tau s}(gamma (1 + lam) s + lam) = 0."""
    tau = theorem1_bound(lam, gamma)
    b = (1 + lam) * gamma
    omega = math.sqrt((b * b + math.sqrt(b**4 + 4 * lam * lam)) / 2)
    s = 1j * omega
    assert abs(s * s + cmath.exp(-tau * s) * (b * s + lam)) < 1e-9 * (omega * omega)


@pytest.mark.parametrize("lam", [0.5 + 0.8j, 1.8 - 0.6j, 3.0 + 2.0j, 2.0])
@pytest.mark.parametrize("degree", [0.0, 1.5])
def test_factor_margin_puts_a_root_on_the_imaginary_axis(lam, degree):
    """The closed form for complex eigenvalues (directed graphs) and for Eq. 16 on equal degrees:
    at the returned tau some s = j omega solves s^2 + d + e^{-tau s}(gamma (1 + lam) s + lam - d),
    and 1 % either side of it none does (that it is the first crossing, the sweep and the
    Chebyshev discretisation of tests/comms/test_delay_golden.py check)."""
    gamma = 2.0
    tau = factor_margin(lam, gamma, degree)
    assert math.isfinite(tau) and tau > 0

    def smallest(t):
        def size(w):
            s = 1j * w
            return abs(s * s + degree + cmath.exp(-t * s) * (gamma * (1 + lam) * s + lam - degree))

        grid = np.linspace(-30, 30, 30001)
        values = np.array([size(w) for w in grid])
        k = int(np.argmin(values))
        best = minimize_scalar(size, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]),
                               method="bounded", options={"xatol": 1e-12})
        return best.fun / (1 + best.x**2)

    assert smallest(tau) < 1e-7
    assert smallest(0.99 * tau) > 1e-4 and smallest(1.01 * tau) > 1e-4


@pytest.mark.parametrize("name", list(GRAPHS))
@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("leader", LEADERS)
def test_symmetric_sweep_equals_the_closed_form(name, gamma, leader):
    adjacency = GRAPHS[name].adjacency
    eigenvalues = np.linalg.eigvalsh(laplacian_of(adjacency, leader))
    closed = min(symmetric_factor_margin(lam, gamma) for lam in eigenvalues)
    assert delay_margin(adjacency, gamma, "symmetric", leader) == pytest.approx(closed, rel=1e-12)
    assert exact_margin_sweep(adjacency, gamma, "symmetric", leader) == pytest.approx(closed,
                                                                                    rel=1e-9)


@pytest.mark.parametrize("name, leader", [("ring5", "node"), ("ring5", "exact"),
                                          ("star5", "exact"), ("complete", "node")])
def test_eq16_on_equal_degrees_closed_form_equals_the_sweep(name, leader):
    """Every running node with the same in-degree d: Eq. 16 diagonalises (the ring, whose
    followers all have d = 2 with the leader or without it, the star's followers with d = 1)."""
    adjacency = gen.complete(6).adjacency if name == "complete" else GRAPHS[name].adjacency
    assert closed_loop(adjacency, leader).regular
    assert delay_margin(adjacency, 2.0, "eq16", leader) == pytest.approx(
        exact_margin_sweep(adjacency, 2.0, "eq16", leader), rel=1e-9)


def directed_graphs():
    rng = np.random.default_rng(3)
    out = [gen.hybrid(2, 3).adjacency, gen.hybrid(2, 3, "all", pilot_links=True).adjacency]
    while len(out) < 5:
        a = (rng.random((7, 7)) < 0.35) * rng.uniform(0.3, 2.0, (7, 7))
        np.fill_diagonal(a, 0.0)
        try:
            closed_loop(a, "exact")
            closed_loop(a, "node")
        except ValueError:
            continue
        out.append(a)
    return out


@pytest.mark.parametrize("k", range(5))
@pytest.mark.parametrize("leader", LEADERS)
def test_directed_graphs_closed_form_sweep_and_a_fine_sweep_agree(k, leader):
    """Complex Laplacian eigenvalues: the closed form per factor against the sweep (symmetric),
    and the sweep against one four times finer (Eq. 16)."""
    a = directed_graphs()[k]
    assert delay_margin(a, 2.0, "symmetric", leader) == pytest.approx(
        exact_margin_sweep(a, 2.0, "symmetric", leader), rel=1e-9)
    assert exact_margin_sweep(a, 2.0, "eq16", leader) == pytest.approx(
        exact_margin_sweep(a, 2.0, "eq16", leader, resolution=0.005), rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(GRAPHS))
@pytest.mark.parametrize("form", ["eq16", "symmetric"])
@pytest.mark.parametrize("leader", LEADERS)
def test_margin_agrees_with_simulation(name, form, leader):
    adjacency = GRAPHS[name].adjacency
    gamma = 1.0 if name in ("ring5", "line4") else 3.0
    margin = delay_margin(adjacency, gamma, form, leader)
    assert math.isfinite(margin)
    assert simulate_growth(adjacency, gamma, form, 0.9 * margin, leader=leader) < 1.0
    assert simulate_growth(adjacency, gamma, form, 1.1 * margin, leader=leader) > 1.0


def test_the_zero_eigenvalue_factor_the_paper_drops():
    """s (s + gamma e^{-tau s}): a lone vehicle's velocity loop, unstable beyond pi / (2 gamma).
    It is part of the paper's all-nodes loop only; the exact leader has no such mode."""
    gamma = 2.0
    assert symmetric_factor_margin(0.0, gamma) == pytest.approx(math.pi / 4)
    lone = np.zeros((1, 1))
    assert simulate_growth(lone, gamma, "symmetric", 0.9 * math.pi / 4, leader="node") < 1.0
    assert simulate_growth(lone, gamma, "symmetric", 1.1 * math.pi / 4, leader="node") > 1.0
    with pytest.raises(ValueError, match="at least one follower"):
        delay_margin(lone)


def test_the_exact_loop_is_the_grounded_laplacian_and_its_margins():
    """The margins of the loop the environment simulates, and the paper's, on its graph and on
    the star, where the paper's loop is about three times too small."""
    paper = gen.paper().adjacency
    report = margins(paper, 2.0, "eq16", simulate=False)
    assert report.leader == "exact"
    np.testing.assert_allclose(report.eigenvalues, [0.381966, 1.0, 2.618034, 4.0], atol=1e-6)
    expected = {("paper", "eq16", "exact"): 0.151892, ("paper", "symmetric", "exact"): 0.152963,
                ("paper", "eq16", "node"): 0.138988, ("paper", "symmetric", "node"): 0.139795,
                ("star5", "eq16", "exact"): 0.370815, ("star5", "symmetric", "exact"): 0.376393,
                ("star5", "eq16", "node"): 0.127068, ("star5", "symmetric", "node"): 0.127932}
    for (name, form, leader), value in expected.items():
        assert delay_margin(GRAPHS[name].adjacency, 2.0, form, leader) == pytest.approx(
            value, abs=1e-6)
    star = GRAPHS["star5"].adjacency
    assert delay_margin(star) / delay_margin(star, leader="node") == pytest.approx(2.92, abs=0.01)


def test_graphs_cut_off_are_refused_naming_the_nodes():
    a = gen.line(4).adjacency.copy()
    a[2, 3] = a[3, 2] = 0.0  # node 3 alone
    with pytest.raises(ValueError, match=r"nodes \[3\] are cut off from the leader"):
        delay_margin(a)
    with pytest.raises(ValueError, match=r"disconnected, nodes \[3\]"):
        delay_margin(a, leader="node")
    one_way = np.zeros((3, 3))
    one_way[0, 1] = one_way[1, 2] = 1.0  # 2 -> 1 -> 0: the leader reaches nobody
    with pytest.raises(ValueError, match=r"nodes \[1, 2\] are cut off from the leader"):
        delay_margin(one_way)
    assert delay_margin(one_way, leader="node") > 0  # a spanning tree rooted at node 2
    two_roots = np.zeros((3, 3))
    two_roots[0, 1] = two_roots[0, 2] = 1.0
    with pytest.raises(ValueError, match="no node reaches every other"):
        delay_margin(two_roots, leader="node")
    for bad, fragment in (({"gamma": 0.0}, "gamma"), ({"form": "eq17"}, "form"),
                          ({"leader": "virtual"}, "leader")):
        with pytest.raises(ValueError, match=fragment):
            delay_margin(gen.paper().adjacency, **bad)


def test_delay_margin_is_fast_on_small_graphs():
    """The evaluation report calls it once per simulated graph."""
    for name in ("paper", "star5", "ring5", "line4"):
        adjacency = GRAPHS[name].adjacency
        for form in ("eq16", "symmetric"):
            delay_margin(adjacency, 2.0, form)
            runs = []
            for _ in range(5):
                start = time.perf_counter()
                delay_margin(adjacency, 2.0, form)
                runs.append(time.perf_counter() - start)
            assert min(runs) < 0.05, (name, form, runs)


def test_the_sweep_reports_progress_and_handles_a_larger_graph():
    topo = gen.random_connected(40, 0.15, np.random.default_rng(2))
    calls = []
    margin = exact_margin_sweep(topo.adjacency, 2.0, "eq16",
                                progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1]
    assert [c[0] for c in calls] == sorted(c[0] for c in calls)
    assert margin == pytest.approx(exact_margin_sweep(topo.adjacency, 2.0, "eq16",
                                                      resolution=0.005), rel=1e-9)
    assert simulate_growth(topo.adjacency, 2.0, "eq16", 0.95 * margin) < 1.0
    assert simulate_growth(topo.adjacency, 2.0, "eq16", 1.05 * margin) > 1.0


# --- the environment against the margin of the loop it simulates ---------------------------

def velocity_growth(policy_name, tau, dt, duration, topology="paper"):
    """Largest |v_i - f| over the last 2 s against that over 2-4 s, in the unsaturated
    double-integrator scenario (public API only)."""
    env = afe.parallel_env("paper-double-integrator", record=True,
                           delay={"kind": "constant", "tau": tau},
                           max_acceleration=1e6, dt=dt, duration=duration, region_radius=1e9,
                           topology={"kind": topology})
    policy = make_policy(policy_name, env.scenario.neighbour_slots, 1e6)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs = env.step(policy.predict(obs)[0])[0]
    t = np.array([frame["time"] for frame in env.history])
    deviation = np.array([np.abs(frame["followers"][:, 3:6] - frame["reference"][3:6]).max()
                          for frame in env.history])
    return deviation[t >= duration - 2].max() / deviation[(t >= 2) & (t < 4)].max()


@pytest.mark.slow
@pytest.mark.parametrize("policy_name, form", [("paper-consensus", "eq16"),
                                               ("paper-consensus:symmetric", "symmetric")])
@pytest.mark.parametrize("topology, dt, duration", [("paper", 0.004, 10.0),
                                                    ("star", 0.01, 12.0)])
def test_the_environment_decays_below_the_exact_margin_and_grows_above(policy_name, form,
                                                                       topology, dt, duration):
    """paper-double-integrator without saturation: a constant delay about 5 % below the exact
    margin of the simulated loop decays, 5 % above it grows. The delays are whole ticks (4-6 %
    each side), and the zero-order hold adds about dt / 2 (1.3 % of the margin at most here)."""
    adjacency = (gen.paper() if topology == "paper" else gen.star(5)).adjacency
    margin = delay_margin(adjacency, 2.0, form, "exact")
    below = math.floor(0.96 * margin / dt) * dt
    above = math.ceil(1.04 * margin / dt) * dt
    assert 0.93 < below / margin < 0.96 and 1.04 <= above / margin < 1.07
    assert velocity_growth(policy_name, below, dt, duration, topology) < 0.6
    assert velocity_growth(policy_name, above, dt, duration, topology) > 1.8


def test_the_star_is_stable_far_beyond_the_papers_loop_margin():
    """On the star the paper's all-nodes margin (0.127 s) is 2.9 times too small for the loop
    the environment simulates: at 0.25 s the environment's formation still converges."""
    star = GRAPHS["star5"].adjacency
    assert delay_margin(star, leader="node") < 0.25 < delay_margin(star)
    assert velocity_growth("paper-consensus", 0.25, 0.01, 12.0, topology="star") < 0.3


# --- the command ----------------------------------------------------------------------------

@pytest.mark.slow
def test_margin_command_json_and_errors(capsys):
    assert main(["margin", "--topology", "paper", "--form", "symmetric", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("eigenvalues", "theorem1_bound", "per_eigenvalue", "exact_margin",
                "simulated_margin", "form", "gamma", "leader"):
        assert key in result
    assert result["leader"] == "exact"
    assert result["exact_margin"] == pytest.approx(result["theorem1_bound"], rel=1e-6)
    assert result["simulated_margin"] == pytest.approx(result["exact_margin"], rel=0.01)
    for topology, form, leader, value in (("paper", "eq16", "exact", 0.151892),
                                          ("paper", "eq16", "node", 0.138988),
                                          ("star", "eq16", "exact", 0.370815),
                                          ("star", "symmetric", "node", 0.127932)):
        assert main(["margin", "--topology", topology, "--form", form, "--leader", leader,
                     "--no-simulate", "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["exact_margin"] == pytest.approx(value, abs=1e-6)
        assert result["leader"] == leader and result["simulated_margin"] is None
    for bad, fragment in ((["--gamma", "0"], "gamma"), (["--topology", "cube"], "invalid"),
                          (["--form", "eq17"], "invalid choice"),
                          (["--leader", "virtual"], "invalid choice"),
                          (["--topology", "proximity"], "nodes [1, 2, 3, 4] are cut off"),
                          (["--topology", "proximity", "--leader", "node"], "disconnected")):
        assert main(["margin", *bad]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1


def test_margin_command_text_names_the_loop_and_reads_directed_graphs(capsys, tmp_path):
    assert main(["margin", "--topology", "hybrid", "--no-simulate"]) == 0
    out = capsys.readouterr().out
    assert "loop exact: the loop the environment simulates" in out
    assert "exact delay margin: 0.16018 s" in out
    path = tmp_path / "ring.txt"
    ring = np.zeros((5, 5))
    ring[np.arange(1, 5), np.arange(4)] = 1.0  # a one-way chain 0 -> 1 -> 2 -> 3 -> 4
    ring[0, 4] = 1.0
    np.savetxt(path, ring)
    assert main(["margin", "--adjacency", str(path), "--leader", "node", "--form",
                 "symmetric", "--no-simulate", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert any(isinstance(v, list) for v in result["eigenvalues"])  # complex: [re, im]
    assert result["exact_margin"] == pytest.approx(
        exact_margin_sweep(ring, 2.0, "symmetric", "node"), rel=1e-9)


def test_margin_command_shows_progress_on_large_graphs(capsys):
    assert main(["margin", "--topology", "random", "--n", "41", "--p", "0.15", "--seed", "1",
                 "--no-simulate", "--json"]) == 0
    captured = capsys.readouterr()
    assert "frequency sweep of about 350 eigenvalue problems of size 40" in captured.err
    assert "frequencies" in captured.err
    assert json.loads(captured.out)["exact_margin"] > 0
