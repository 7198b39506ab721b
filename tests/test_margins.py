"""Delay margins: Theorem 1 against an independent root check, the exact margin by two methods,
and both against simulation of the delay equation."""

import cmath
import json
import math

import numpy as np
import pytest

from auv_formation_env.analysis import (
    exact_margin_sweep,
    simulate_growth,
    symmetric_factor_margin,
    theorem1_bound,
)
from auv_formation_env.cli import main
from auv_formation_env.comms import generators as gen

GRAPHS = {"paper": gen.paper(), "ring5": gen.ring(5), "star5": gen.star(5), "line4": gen.line(4)}


@pytest.mark.parametrize("lam", [0.38, 0.83, 2.0, 4.48, 10.0])
@pytest.mark.parametrize("gamma", [0.5, 2.0, 5.0])
def test_theorem1_bound_puts_a_root_on_the_imaginary_axis(lam, gamma):
    """At tau = Eq. 18, s = j omega0 must solve s^2 + e^{-tau s}(gamma (1 + lam) s + lam) = 0."""
    tau = theorem1_bound(lam, gamma)
    b = (1 + lam) * gamma
    omega = math.sqrt((b * b + math.sqrt(b**4 + 4 * lam * lam)) / 2)
    s = 1j * omega
    assert abs(s * s + cmath.exp(-tau * s) * (b * s + lam)) < 1e-9 * (omega * omega)


@pytest.mark.parametrize("name", list(GRAPHS))
@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.0])
def test_symmetric_sweep_equals_the_closed_form(name, gamma):
    topo = GRAPHS[name]
    closed = min(symmetric_factor_margin(lam, gamma) for lam in topo.eigenvalues)
    assert exact_margin_sweep(topo.adjacency, gamma, "symmetric") == pytest.approx(closed,
                                                                                 rel=1e-6)


@pytest.mark.parametrize("name", list(GRAPHS))
@pytest.mark.parametrize("gamma", [1.0, 3.0])
@pytest.mark.parametrize("form", ["eq16", "symmetric"])
def test_margin_agrees_with_simulation(name, gamma, form):
    adjacency = GRAPHS[name].adjacency
    margin = exact_margin_sweep(adjacency, gamma, form)
    assert math.isfinite(margin)
    assert simulate_growth(adjacency, gamma, form, 0.9 * margin) < 1.0
    assert simulate_growth(adjacency, gamma, form, 1.1 * margin) > 1.0


def test_the_zero_eigenvalue_factor_the_paper_drops():
    """s (s + gamma e^{-tau s}): a lone vehicle's velocity loop, unstable beyond pi / (2 gamma)."""
    gamma = 2.0
    assert symmetric_factor_margin(0.0, gamma) == pytest.approx(math.pi / 4)
    lone = np.zeros((1, 1))
    assert simulate_growth(lone, gamma, "symmetric", 0.9 * math.pi / 4) < 1.0
    assert simulate_growth(lone, gamma, "symmetric", 1.1 * math.pi / 4) > 1.0


def test_margin_command_json_and_errors(capsys):
    assert main(["margin", "--topology", "paper", "--form", "symmetric", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("eigenvalues", "theorem1_bound", "per_eigenvalue", "exact_margin",
                "simulated_margin", "form", "gamma"):
        assert key in result
    assert result["exact_margin"] == pytest.approx(result["theorem1_bound"], rel=1e-6)
    assert result["simulated_margin"] == pytest.approx(result["exact_margin"], rel=0.01)
    for bad, fragment in ((["--gamma", "0"], "gamma"), (["--topology", "cube"], "invalid"),
                          (["--form", "eq17"], "invalid choice")):
        assert main(["margin", *bad]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1
