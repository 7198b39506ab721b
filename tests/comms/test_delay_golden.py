"""Golden tests: the environment and the margins against an independent solution of the delay
equations, written here from the paper's equations and nothing of the production loop.

- A method-of-steps solver (scipy's DOP853 on each interval of one delay, the delayed terms read
  from the previous intervals' dense output) for the §4.1 loop on the double integrator, Eq. 16
  as printed and its symmetric form (Eq. 21-27), with the virtual leader exact, and for the
  §4.2 loop: Eq. 35-36 on the Eq. 29 vehicles, both forms. The environment runs the baselines
  with zero loss, a constant delay and no saturation at two steps, dt and dt / 2; its
  zero-order hold is first order in dt, so the Richardson combination 2 e(dt / 2) - e(dt)
  removes that term, and what is left must match the delay equation to 1e-3 of the error's
  range. Removing one delayed term from a law changes the trajectory by about 1e-2 (v_i(t - tau)
  made current in Eq. 16's sum: 1.6e-2; the delayed term outside the sum made current: 8e-3;
  the own velocity of Eq. 35's symmetric form made current: 4e-2), and the two forms differ by
  1e-1.
- A Chebyshev pseudospectral discretisation of the same delay equations (the infinitesimal
  generator on [-tau, 0]), whose rightmost root crosses zero at the delay margin; it must agree
  with ``auv_formation_env.analysis`` to 1e-7, well below the 0.7 % between the two forms.
"""

from __future__ import annotations

import bisect
import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import auv_formation_env as afe
from auv_formation_env.analysis import delay_margin, exact_margin_sweep, margins
from auv_formation_env.app.policies import resolve_policy

# One worker runs the whole module: its module-scoped fixture `golden` is built once.
pytestmark = pytest.mark.xdist_group("test_delay_golden")

#: The paper's §4 graph as printed: node 0 the leader, a_ij > 0 when i hears j.
PAPER = np.array([[0, 1, 1, 0, 0],
                  [1, 0, 0, 1, 1],
                  [1, 0, 0, 0, 1],
                  [0, 1, 0, 0, 0],
                  [0, 1, 1, 0, 0]], dtype=float)
GAINS = np.array([2.0, 2.0, 1.0])  # gamma on x and y, gamma_z on z (§4)
FOLLOWERS = 4
#: The paper-heterogeneous preset's Eq. 29 vehicles (its description lists them).
DAMPING = (0.04, 0.06, 0.08, 0.10)
A_GAIN, B_GAIN = -0.3, 0.2
STATE_DELAY = (0.05, 0.10, 0.15, 0.20)


# --- an independent solver of delay equations -----------------------------------------------

class MethodOfSteps:
    """y' = rhs(t, y, past) on [0, t_end], one interval of length ``step`` (at most the smallest
    delay) at a time; ``past(s)`` is the solution at any s up to the interval's start (before 0:
    the initial value, held)."""

    def __init__(self, rhs, y0: np.ndarray, step: float):
        self.rhs, self.y0, self.step = rhs, np.asarray(y0, dtype=float), step
        self.starts: list[float] = []
        self.pieces: list = []

    def __call__(self, s: float) -> np.ndarray:
        if s <= 0 or not self.pieces:
            return self.y0
        k = min(bisect.bisect_right(self.starts, s) - 1, len(self.pieces) - 1)
        return self.pieces[k](s)

    def solve(self, t_end: float) -> MethodOfSteps:
        t, y = 0.0, self.y0
        while t < t_end - 1e-12:
            t1 = min(t + self.step, t_end)
            sol = solve_ivp(lambda s, yy: self.rhs(s, yy, self), (t, t1), y, method="DOP853",
                            rtol=1e-10, atol=1e-10, dense_output=True)
            self.starts.append(t)
            self.pieces.append(sol.sol)
            t, y = t1, sol.y[:, -1]
        return self


def _split(y):
    return y[:3 * FOLLOWERS].reshape(FOLLOWERS, 3), y[3 * FOLLOWERS:].reshape(FOLLOWERS, 3)


#: Weights of the followers' links, rows i = 1..4, columns j = 0..4 (the leader first).
LINKS = PAPER[1:]
DEGREE = LINKS.sum(axis=1)[:, None]


def eq16_rhs(form: str, tau: float, start: dict):
    """§4.1 on the double integrator. For t >= tau (messages have arrived), per axis:
    u_i = f' - gamma (v_i(t - tau) - f(t - tau))
          - sum_j a_ij [(x_i(.) - x_j(t - tau)) - (delta_i - delta_j)]
          - gamma sum_j a_ij (v_i(t - tau) - v_j(t - tau)),
    x_i(.) = x_i(t) (Eq. 16 as printed) or x_i(t - tau) (symmetric); node 0 is the reference
    point r(t) = r0 + f t exactly, with delta_0 = 0; f' = 0. Before tau nothing has arrived
    and u_i = f' - gamma (v_i(t) - f)."""
    r0, f, delta = start["r0"], start["f"], start["delta"]
    offsets = np.vstack((np.zeros(3), delta))

    def rhs(t, y, past):
        p, v = _split(y)
        if t < tau:
            u = -GAINS * (v - f)
        else:
            pd, vd = _split(past(t - tau))
            nodes_p = np.vstack((r0 + f * (t - tau), pd))  # x_j(t - tau), j = 0..4
            nodes_v = np.vstack((f, vd))
            own = p if form == "eq16" else pd
            position = DEGREE * (own - delta) - LINKS @ (nodes_p - offsets)
            velocity = DEGREE * vd - LINKS @ nodes_v
            u = -GAINS * (vd - f) - position - GAINS * velocity
        return np.concatenate((v.ravel(), u.ravel()))

    return rhs


def eq35_rhs(form: str, tau: float, start: dict):
    """§4.2: the Eq. 29 vehicles v' = -c_i v + A tanh(v) + B tanh(v(t - tau_i)) + u_i under
    u_i = c K e_i - A tanh(v_i(t)) - B tanh(v_i(t - tau_i)) (Eq. 36, c = 1, K = [1, 2]) with
    e_i = sum_j a_ij ((x_j(t - tau) - delta_j) - (x_i(.) - delta_i), v_j(t - tau) - v_i(.))
    (Eq. 35, the leader's weight the pinning gain), x_i(.), v_i(.) current (as printed) or at
    t - tau (symmetric); e_i = 0 before tau. Each vehicle's own delay tau_i in both places."""
    r0, f, delta = start["r0"], start["f"], start["delta"]
    offsets = np.vstack((np.zeros(3), delta))
    damping = np.array(DAMPING)[:, None]
    rows = np.arange(FOLLOWERS)

    def rhs(t, y, past):
        p, v = _split(y)
        own_lag = np.array([_split(past(t - STATE_DELAY[i]))[1][i] for i in rows])
        u = -A_GAIN * np.tanh(v) - B_GAIN * np.tanh(own_lag)
        if t >= tau:
            pd, vd = _split(past(t - tau))
            nodes_p = np.vstack((r0 + f * (t - tau), pd))
            nodes_v = np.vstack((f, vd))
            own_p, own_v = (p, v) if form == "eq35" else (pd, vd)
            e_position = LINKS @ (nodes_p - offsets) - DEGREE * (own_p - delta)
            e_velocity = LINKS @ nodes_v - DEGREE * own_v
            u = u + 1.0 * e_position + 2.0 * e_velocity
        acc = -damping * v + A_GAIN * np.tanh(v) + B_GAIN * np.tanh(own_lag) + u
        return np.concatenate((v.ravel(), acc.ravel()))

    return rhs


# --- the environment, through its public API ------------------------------------------------

def run_env(preset: str, policy_name: str, tau: float, dt: float, duration: float):
    env = afe.parallel_env(preset, record=True, delay={"kind": "constant", "tau": tau}, dt=dt,
                           duration=duration, max_acceleration=1e6, region_radius=1e9)
    s = env.scenario
    policy = resolve_policy(policy_name, s.neighbour_slots, s.max_acceleration, s)
    obs, _ = env.reset(seed=3)
    memory = None
    while env.agents:
        actions, memory = policy.predict(obs, state=memory)
        obs = env.step(actions)[0]
    frames = env.history
    errors = np.array([fr["followers"][:, 0:3] - fr["reference"][0:3] - fr["offsets"]
                       for fr in frames])
    first = frames[0]
    start = {"r0": first["reference"][0:3], "f": first["reference"][3:6],
             "delta": first["offsets"], "y0": np.concatenate(
                 (first["followers"][:, 0:3].ravel(), first["followers"][:, 3:6].ravel()))}
    np.testing.assert_allclose(start["f"], [5.0, 0.0, 0.0])  # the preset's straight path
    return np.array([fr["time"] for fr in frames]), errors, start


def extrapolated_run(preset, policy_name, tau, dt, duration):
    """2 e(dt / 2) - e(dt) on the dt grid: the zero-order hold's first-order error removed."""
    times, coarse, start = run_env(preset, policy_name, tau, dt, duration)
    _, fine, _ = run_env(preset, policy_name, tau, dt / 2, duration)
    return times, 2 * fine[::2] - coarse, start


def solve(rhs, start, step, times):
    sol = MethodOfSteps(rhs, start["y0"], step).solve(times[-1])
    return np.array([_split(sol(t))[0] - start["r0"] - start["f"] * t - start["delta"]
                     for t in times])


def relative_gap(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


CASES = {  # policy: preset, its form, the delay equations, dt, duration (s)
    "paper-consensus": ("paper-double-integrator", "eq16", eq16_rhs, 0.02, 10.0),
    "paper-consensus:symmetric": ("paper-double-integrator", "symmetric", eq16_rhs, 0.02, 10.0),
    "paper-heterogeneous": ("paper-heterogeneous", "eq35", eq35_rhs, 0.01, 8.0),
    "paper-heterogeneous:symmetric": ("paper-heterogeneous", "symmetric", eq35_rhs, 0.01, 8.0),
}
TAU = 0.1  # inside both loops' margins: errors decay, nothing amplifies the hold's error


@pytest.fixture(scope="module")
def golden():
    """Per policy: the environment's extrapolated errors, its form, and both forms' delay
    equations from the same initial state (one seed, so one solution per preset and form)."""
    out, solved = {}, {}
    for name, (preset, form, make_rhs, dt, duration) in CASES.items():
        times, errors, start = extrapolated_run(preset, name, TAU, dt, duration)
        step = TAU if make_rhs is eq16_rhs else min(TAU, *STATE_DELAY)
        forms = ("eq16", "symmetric") if make_rhs is eq16_rhs else ("eq35", "symmetric")
        for f in forms:
            if (preset, f) not in solved:
                solved[preset, f] = solve(make_rhs(f, TAU, start), start, step, times)
        out[name] = (errors, {f: solved[preset, f] for f in forms}, form)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_environment_solves_the_delay_equation_of_its_law(golden, name):
    errors, solutions, form = golden[name]
    assert relative_gap(errors, solutions[form]) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_the_golden_solutions_tell_the_two_forms_apart(golden, name):
    errors, solutions, form = golden[name]
    (other,) = [f for f in solutions if f != form]
    assert relative_gap(solutions[form], solutions[other]) > 5e-2
    assert relative_gap(errors, solutions[other]) > 5e-2


# --- an independent margin: Chebyshev collocation of the infinitesimal generator ------------

def chebyshev(n: int):
    """Trefethen's differentiation matrix on the n + 1 Chebyshev points x_k = cos(k pi / n)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    d = (c[:, None] / c[None, :]) / (dx + np.eye(n + 1))
    return d - np.diag(d.sum(axis=1))


def first_order_loop(adjacency, form: str, leader: str, gamma: float):
    """(A0, A1) with y' = A0 y(t) + A1 y(t - tau), y = (x, v) of the nodes that run Eq. 16
    (followers when the leader is exact, every node otherwise), written from the law."""
    a = np.asarray(adjacency, dtype=float)
    run = list(range(1, len(a))) if leader == "exact" else list(range(len(a)))
    k = len(run)
    a0, a1 = np.zeros((2 * k, 2 * k)), np.zeros((2 * k, 2 * k))
    for r, i in enumerate(run):
        a0[r, k + r] = 1.0
        a1[k + r, k + r] -= gamma  # -gamma v_i(t - tau)
        for j in np.nonzero(a[i])[0]:
            w = a[i, j]
            (a0 if form == "eq16" else a1)[k + r, r] -= w  # -a_ij x_i(.)
            a1[k + r, k + r] -= gamma * w  # -gamma a_ij v_i(t - tau)
            if j in run:  # an exact leader's x_0 and v_0 are zero in error coordinates
                c = run.index(j)
                a1[k + r, c] += w
                a1[k + r, k + c] += gamma * w
    return a0, a1


def rightmost_root(a0, a1, tau: float, nodes: int, consensus: bool) -> float:
    m = len(a0)
    generator = np.kron(chebyshev(nodes) * (2.0 / tau), np.eye(m))  # theta = tau (x - 1) / 2
    generator[:m] = 0.0
    generator[:m, :m] = a0  # row theta = 0: the equation itself
    generator[:m, -m:] = a1  # theta = -tau
    roots = np.linalg.eigvals(generator)
    if consensus:  # the node loop's root s = 0 (a common shift) is not a stability question
        roots = np.delete(roots, np.argmin(np.abs(roots)))
    return float(roots.real.max())


def chebyshev_margin(adjacency, form, leader, gamma=2.0, nodes=12) -> float:
    a0, a1 = first_order_loop(adjacency, form, leader, gamma)
    consensus = leader == "node"
    taus = np.arange(0.05, 2.0, 0.05)
    for lo, hi in itertools.pairwise(taus):
        if rightmost_root(a0, a1, hi, nodes, consensus) > 0:
            return brentq(lambda t: rightmost_root(a0, a1, t, nodes, consensus), lo, hi,
                          xtol=1e-12)
    return math.inf


STAR = np.zeros((5, 5))
STAR[0, 1:] = STAR[1:, 0] = 1.0
DIRECTED = np.array([[0, 0, 0, 0, 0],  # a chain from the leader with a one-way shortcut
                     [1.0, 0, 0, 0, 0.5],
                     [0, 2.0, 0, 0, 0],
                     [1.0, 0, 1.0, 0, 0],
                     [0, 0, 0, 1.5, 0]])
GRAPHS = {"paper": PAPER, "star": STAR, "directed": DIRECTED}


@pytest.mark.parametrize("graph", list(GRAPHS))
@pytest.mark.parametrize("leader", ["exact", "node"])
def test_margins_agree_with_a_chebyshev_discretisation(graph, leader):
    a = GRAPHS[graph]
    for form in ("eq16", "symmetric"):
        independent = chebyshev_margin(a, form, leader)
        assert delay_margin(a, 2.0, form, leader) == pytest.approx(independent, rel=1e-7)
        assert exact_margin_sweep(a, 2.0, form, leader) == pytest.approx(independent, rel=1e-7)
        report = margins(a, 2.0, form, simulate=False, leader=leader)
        assert report.exact_margin == pytest.approx(independent, rel=1e-7)


def test_the_chebyshev_margins_resolve_the_two_forms():
    """Eq. 16 and the symmetric form differ by 0.7 % on the paper's graph (exact loop), 0.6 % on
    the paper's own loop; the independent margins separate them by far more than their error."""
    for leader, gap in (("exact", 0.0070), ("node", 0.0058)):
        eq16 = chebyshev_margin(PAPER, "eq16", leader)
        symmetric = chebyshev_margin(PAPER, "symmetric", leader)
        assert symmetric / eq16 - 1 == pytest.approx(gap, abs=5e-4)
        assert chebyshev_margin(PAPER, "eq16", leader, nodes=20) == pytest.approx(eq16, rel=1e-10)
