"""Delay margins of the paper's consensus law on the double integrator (Chen et al. 2022, §3.1).

One constant delay tau on every link, per axis, in error coordinates (Eq. 19-22). Two loops:

- ``leader="exact"`` (the default) is **the loop the environment simulates**. Node 0, the virtual
  leader, is held exactly on the reference path, so its error is zero for all time and only the
  followers run the law. Their loop has the grounded Laplacian ``M = D - A_f``: the Laplacian with
  the leader's row and column removed, ``D = diag(d_i)`` the followers' in-degrees *including*
  the leader's link weights a_i0, ``A_f`` the adjacency among the followers. Every follower must
  be reached from the leader (otherwise ``M`` is singular and there is no margin).
- ``leader="node"`` is the paper's own loop (the proof's Eq. 21-27): every node of the graph runs
  the law, ``M = L = D - A`` over all nodes. The root s = 0 with eigenvector 1 (a common shift of
  every position) is the consensus mode and is excluded; the graph must be connected (directed:
  have a spanning tree).

Two forms (``form``):

- ``"symmetric"``, the loop the proof's Eq. 21-27 analyses: own and neighbour positions both
  delayed, ``s^2 x + e^{-tau s} (M x + gamma s (I + M) x) = 0``. It diagonalises: per
  eigenvalue lambda of M the factor ``s^2 + e^{-tau s} (gamma (1 + lambda) s + lambda)``. (Eq. 20,
  the per-agent law, still uses the agent's current position; the symmetric form is Eq. 21-27's.)
- ``"eq16"``, Eq. 16 as printed: own *current* position against the neighbour's delayed one,
  ``Delta(s) = s^2 I + D + e^{-tau s} (-A + gamma s (I + M))``. D and A do not commute in
  general, so it does not diagonalise; when every running node has the same in-degree d
  (rings, complete graphs, the star seen from its centre) it does, with the factor
  ``s^2 + d + e^{-tau s} (gamma (1 + lambda) s + lambda - d)``.

**Theorem 1 bound**: Eq. 18 per nonzero real eigenvalue. **Exact margin**: the smallest tau > 0
at which a root reaches the imaginary axis (the loop is checked stable at tau = 0 first; if it
is not, the margin is 0). Retarded equations gain roots only from Re s = -inf, so the first
crossing is where stability is lost.

- Per factor in closed form (:func:`factor_margin`): at s = j omega, ``e^{-j omega tau} = z`` with
  ``z = (omega^2 - d) / (lambda - d + j omega gamma (1 + lambda))``, and |z| = 1 is the quartic
  ``omega^4 - (2 d + |b|^2) omega^2 - 2 Im(c conj(b)) omega + d^2 - |c|^2 = 0``
  (``b = gamma (1 + lambda)``, ``c = lambda - d``); each real root gives
  ``tau = (-sign(omega) arg z mod 2 pi) / |omega|``. For real lambda > 0 and d = 0 this is Eq. 18;
  for lambda = 0 (the node loop's consensus factor) it is pi / (2 gamma). Complex eigenvalues
  (directed graphs) are handled the same way. Cost: one eigen-decomposition of M, O(n^3).
- Otherwise (Eq. 16 on a graph of unequal degrees) by a **frequency sweep**
  (:func:`exact_margin_sweep`): ``Delta(j omega) = P(omega) + z Q(omega)`` with P diagonal, so at
  each omega the z solving det(P + z Q) = 0 are ``-1 / eig(P^-1 Q)``. Where one crosses |z| = 1
  the loop has the root j omega at ``tau = -arg z / omega (mod 2 pi / omega)``. The sweep
  evaluates a geometric grid from ``omega_max / 10^3`` to ``omega_max`` (a bound above every
  crossing frequency, from ||Delta v|| = 0 with |z| = 1), about 350 frequencies at the default 2 %
  spacing; where the number of z inside the unit circle changes between two frequencies, the
  crossing eigenvalue is matched across the interval (an assignment on the eigenvalues near the
  circle; the interval is subdivided until the matching accounts for the change), and the
  crossings that can set the minimum are refined with Brent's method on the tracked |z|.
  **Cost**: about 350 eigenvalue problems of size n (O(n^3) each, batched for small n) plus about
  ten per refined crossing: measured, 5 nodes 4-9 ms, 80 nodes 3 s, 200 nodes 19 s of CPU with
  one BLAS thread. Two crossings of opposite direction inside one 2 % interval (a root grazing
  the axis) would be missed; ``resolution`` makes the grid finer.

**Simulated margin**: bisection on tau with a direct simulation of the delay equation
(:func:`simulate_growth`), of the same loop, each run judged by the growth rate of its error
envelope with a polynomial factor allowed (:func:`~.simulate.growth_factor`), so that a repeated
eigenvalue's t^q e^{sigma t} below the margin is not taken for growth.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..validation import InputError
from .closed_forms import factor_margin, theorem1_bound
from .loop import Progress, check_arguments, closed_loop
from .margin_sweep import sweep_margin
from .simulate import simulated_margin

# --- one number, and the whole report -------------------------------------------------------


def delay_margin(adjacency: np.ndarray, gamma: float = 2.0, form: str = "eq16",
                 leader: str = "exact", progress: Progress | None = None) -> float:
    """The exact delay margin (s) of the paper's law on the graph ``adjacency`` (node 0 the
    leader): ``leader="exact"`` the loop the environment simulates, ``"node"`` the paper's
    all-nodes loop; ``form`` "eq16" (as printed) or "symmetric" (Eq. 21-27). Closed form per
    eigenvalue where the loop diagonalises, else the frequency sweep (see the module
    docstring). ``ValueError`` for a graph that the leader does not reach (exact) or a
    disconnected one (node)."""
    check_arguments(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    if form == "symmetric" or loop.regular:
        d = 0.0 if form == "symmetric" else float(loop.degree[0])
        return float(min(factor_margin(lam, gamma, d) for lam in loop.eigenvalues()))
    return float(sweep_margin(loop, gamma, form, progress=progress))


@dataclass(frozen=True)
class MarginReport:
    """Everything the ``margin`` command prints (JSON keys as the issue names them).

    ``eigenvalues`` are those of M (the grounded Laplacian for ``leader="exact"``, the Laplacian
    for "node"): numbers, or ``[re, im]`` pairs when complex. ``per_eigenvalue`` rows hold the
    eigenvalue, its Eq. 18 bound (real nonzero eigenvalues) and, where the loop diagonalises,
    the factor's exact margin."""

    eigenvalues: list
    #: Eq. 18's minimum over the nonzero real eigenvalues; None where M has complex eigenvalues
    #: (a directed graph), for which Theorem 1 gives no bound.
    theorem1_bound: float | None
    per_eigenvalue: list[dict]
    exact_margin: float
    simulated_margin: float | None
    form: str
    gamma: float
    leader: str = "exact"


def _plain(value: complex):
    if abs(value.imag) < 1e-12:
        return float(value.real) + 0.0
    return [float(value.real), float(value.imag)]


#: Most nodes :func:`margins` takes: one eigen-decomposition, O(n^3) (the ``topology``
#: command's bound); the frequency sweep (Eq. 16, unequal degrees: about 350 of them) and the
#: simulated margin (12 simulations of about 20,000 steps of (n, n) products, O(n^2) memory per
#: step kept) at most :data:`COSTLY_MAX_NODES` (measured: 100 nodes 18 s for the sweep and 15 s
#: for the bisection on the shared 2-core machine; 200 nodes 19 s of sweep CPU alone).
MAX_NODES = 2000
COSTLY_MAX_NODES = 200


def check_size(nodes: int, form: str, regular: bool, simulate: bool) -> None:
    """Refuse a graph beyond the stated bounds, before any work, naming what would cost."""
    if nodes > MAX_NODES:
        raise InputError(f"adjacency: got {nodes} running nodes; allowed: at most {MAX_NODES} "
                         "for the margin analysis (an O(n^3) eigen-decomposition and dense "
                         "(n, n) matrices)")
    if form == "eq16" and not regular and nodes > COSTLY_MAX_NODES:
        raise InputError(f"adjacency: got {nodes} running nodes of unequal degree with form "
                         f"eq16; allowed: at most {COSTLY_MAX_NODES} for its frequency sweep "
                         "(about 350 eigenvalue problems of size n), or --form symmetric")
    if simulate and nodes > COSTLY_MAX_NODES:
        raise InputError(f"adjacency: got {nodes} running nodes with the simulated margin; "
                         f"allowed: at most {COSTLY_MAX_NODES} for its 12 simulations, or "
                         "--no-simulate")


def margins(adjacency: np.ndarray, gamma: float = 2.0, form: str = "eq16",
            simulate: bool = True, leader: str = "exact",
            progress: Progress | None = None) -> MarginReport:
    """Theorem 1 bound, exact margin and (optionally) simulated margin of a graph's loop."""
    check_arguments(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    check_size(loop.n, form, loop.regular, simulate)
    eig = loop.eigenvalues()
    diagonal = form == "symmetric" or loop.regular
    d = 0.0 if form == "symmetric" else float(loop.degree[0])
    per = []
    for lam in eig:
        row = {"eigenvalue": _plain(lam)}
        real = abs(lam.imag) < 1e-12
        if real and lam.real > 1e-9:
            row["theorem1_bound"] = theorem1_bound(lam.real, gamma)
        if diagonal:
            row["exact_margin"] = factor_margin(lam, gamma, d)
        per.append(row)
    # Theorem 1 assumes real eigenvalues: with complex ones (directed graphs) the minimum over
    # the real ones bounds nothing (0.2236 s where the exact margin is 0.1205 s), so it is None.
    complex_eigenvalues = bool(np.any(np.abs(eig.imag) > 1e-12))
    bounds = [] if complex_eigenvalues else [r["theorem1_bound"] for r in per
                                             if "theorem1_bound" in r]
    if diagonal:
        exact = min(r["exact_margin"] for r in per)
    else:
        exact = sweep_margin(loop, gamma, form, progress=progress)
    simulated = (simulated_margin(adjacency, gamma, form, exact, leader)
                 if simulate and math.isfinite(exact) and exact > 0 else None)
    theorem1 = None if complex_eigenvalues else (min(bounds) if bounds else math.inf)
    return MarginReport([_plain(v) for v in eig], theorem1, per, exact, simulated, form,
                        float(gamma), leader)


def stderr_progress(label: str) -> Progress:
    """A :data:`Progress` that rewrites one line on stderr."""
    def report(done: int, total: int) -> None:
        end = "\n" if done >= total else ""
        print(f"\r{label}: {done}/{total} frequencies", end=end, file=sys.stderr, flush=True)
    return report
