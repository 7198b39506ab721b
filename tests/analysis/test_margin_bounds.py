"""The margin analysis on graphs with repeated eigenvalues (a Jordan block), the Theorem 1 key
where it bounds nothing, and the ``margin`` command's inputs bounded like evaluate's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_formation_env.analysis import margins
from auv_formation_env.app.cli import main


def directed_chain(n: int) -> np.ndarray:
    """0 -> 1 -> ... -> n - 1: each follower hears the one before it; the grounded Laplacian
    I - (shift) is one Jordan block of eigenvalue 1."""
    a = np.zeros((n, n))
    a[np.arange(1, n), np.arange(n - 1)] = 1.0
    return a


@pytest.mark.slow
@pytest.mark.parametrize(("form", "exact"), [("symmetric", 0.376393), ("eq16", 0.370815)])
def test_simulated_margin_within_one_percent_on_a_directed_chain(form, exact, tmp_path,
                                                                 capsys):
    path = tmp_path / "chain6.txt"
    np.savetxt(path, directed_chain(6))
    assert main(["margin", "--adjacency", str(path), "--form", form, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["exact_margin"] == pytest.approx(exact, abs=1e-6)
    # the ratio of two windows gave 0.3557 and 0.3507 s here (5.5 % low): t^4 e^{sigma t}
    assert result["simulated_margin"] == pytest.approx(exact, rel=0.01)


def test_theorem1_bound_is_null_where_eigenvalues_are_complex(capsys):
    rng = np.random.default_rng(3)
    a = (rng.random((7, 7)) < 0.35) * rng.uniform(0.3, 2.0, (7, 7))
    np.fill_diagonal(a, 0.0)
    a[1:, 0] = np.maximum(a[1:, 0], 0.5)  # the leader reaches every follower
    report = margins(a, simulate=False)
    assert any(isinstance(v, list) for v in report.eigenvalues)  # complex ones
    assert report.theorem1_bound is None
    real = margins(directed_chain(6) + directed_chain(6).T, simulate=False)  # undirected line
    assert real.theorem1_bound is not None and real.theorem1_bound > 0


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--adjacency", "huge.txt"], "adjacency: weight 1e+308 at (1, 0); allowed: weights in "
                                  "[0, 1e+06]"),
    (["--seed", "-1"], "argument --seed: got -1; allowed: an integer >= 0"),
    (["--topology", "knn", "--area", "-5"], "argument --area: got -5; allowed: a number > 0"),
    (["--topology", "proximity", "--range", "0"], "argument --range: got 0; allowed: a number"),
    (["--gamma", "1e308"], "gamma: got 1e+308; allowed: a finite gain in (0, 1000]"),
    (["--topology", "line", "--n", "10001"], "--n: got 10001 nodes; allowed: at most 2001"),
    (["--topology", "line", "--n", "300", "--no-simulate"],
     "got 299 running nodes of unequal degree with form eq16; allowed: at most 200"),
    (["--topology", "ring", "--n", "300"],
     "got 299 running nodes with the simulated margin; allowed: at most 200"),
    (["--topology", "knn", "--k", "100"], "k: got 100; allowed: an integer in 1..4"),
])
def test_margin_inputs_are_bounded(argv, fragment, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.savetxt("huge.txt", np.array([[0.0, 0.0], [1e308, 0.0]]))
    assert main(["margin", *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1
