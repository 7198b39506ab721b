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
(:func:`simulate_growth`), of the same loop.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

FORMS = ("eq16", "symmetric")
LEADERS = ("exact", "node")

#: progress(done, total) during a sweep.
Progress = Callable[[int, int], None]


def _check(gamma: float, form: str, leader: str = "exact") -> None:
    if not (isinstance(gamma, (int, float, np.floating)) and math.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: got {gamma!r}; allowed: a finite gain > 0")
    if form not in FORMS:
        raise ValueError(f"form: got {form!r}; allowed: {', '.join(FORMS)}")
    if leader not in LEADERS:
        raise ValueError(f"leader: got {leader!r}; allowed: {', '.join(LEADERS)}")


# --- the closed loop ------------------------------------------------------------------------


@dataclass(frozen=True)
class Loop:
    """The nodes that run the law and their coupling.

    Attributes:
        degree: ``(n,)`` in-degrees d_i over the whole graph (the leader's weights included).
        adjacency: ``(n, n)`` weights among the running nodes.
        nodes: ``(n,)`` their indices in the graph.
        leader: "exact" or "node".
    """

    degree: np.ndarray
    adjacency: np.ndarray
    nodes: np.ndarray
    leader: str

    @property
    def n(self) -> int:
        return len(self.degree)

    @property
    def laplacian(self) -> np.ndarray:
        """M: the grounded Laplacian (exact) or the Laplacian (node)."""
        return np.diag(self.degree) - self.adjacency

    @property
    def symmetric(self) -> bool:
        return bool(np.array_equal(self.adjacency, self.adjacency.T))

    @property
    def regular(self) -> bool:
        """Every running node has the same in-degree (Eq. 16 then diagonalises)."""
        return bool(np.ptp(self.degree) <= 1e-12 * max(1.0, float(np.max(self.degree))))

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of M, sorted by real part (real for undirected graphs)."""
        m = self.laplacian
        values = (np.linalg.eigvalsh(m).astype(complex) if self.symmetric else
                  np.linalg.eigvals(m))
        tiny = 1e-12 * max(1.0, float(np.abs(values).max()))
        real = np.where(np.abs(values.real) < tiny, 0.0, values.real)
        imag = np.where(np.abs(values.imag) < tiny, 0.0, values.imag)
        order = np.lexsort((imag, real))
        return (real + 1j * imag)[order]


def _reached(flows: np.ndarray, root: int) -> np.ndarray:
    """Mask of the nodes that ``root``'s information reaches; ``flows[i, j]``: j -> i."""
    reached = np.zeros(len(flows), dtype=bool)
    reached[root] = True
    frontier = reached.copy()
    while frontier.any():
        nxt = flows[:, frontier].any(axis=1) & ~reached
        reached |= nxt
        frontier = nxt
    return reached


def closed_loop(adjacency: np.ndarray, leader: str = "exact") -> Loop:
    """The loop of ``leader`` (see the module docstring) of the graph ``adjacency``
    (``a_ij > 0``: i receives from j; node 0 is the leader).

    Raises ``ValueError`` (one line, naming the nodes cut off) for a graph not connected from
    the leader (exact) or disconnected (node), and for a malformed adjacency.
    """
    from ..comms.topology import validate_adjacency

    if leader not in LEADERS:
        raise ValueError(f"leader: got {leader!r}; allowed: {', '.join(LEADERS)}")
    a = np.array(adjacency, dtype=float)
    validate_adjacency(a, directed=True)
    n = len(a)
    degree = a.sum(axis=1)
    flows = a > 0
    if leader == "exact":
        if n < 2:
            raise ValueError("adjacency: got 1 node, the leader alone; allowed: a leader "
                             "(node 0) and at least one follower for --leader exact")
        cut = np.nonzero(~_reached(flows, 0))[0]
        if len(cut):
            raise ValueError(f"adjacency: nodes {cut.tolist()} are cut off from the leader "
                             "(node 0), so the simulated loop has no delay margin; allowed: a "
                             "graph in which the leader reaches every node")
        return Loop(degree[1:], a[1:, 1:], np.arange(1, n), leader)
    undirected = flows | flows.T
    if not _reached(undirected, 0).all():
        cut = np.nonzero(~_reached(undirected, 0))[0]
        raise ValueError(f"adjacency: the graph is disconnected, nodes {cut.tolist()} are cut "
                         "off from node 0; allowed: a connected graph for --leader node")
    if not any(_reached(flows, r).all() for r in range(n)):
        cut = np.nonzero(~_reached(flows, 0))[0]
        raise ValueError(f"adjacency: no node reaches every other along the directed links "
                         f"(nodes {cut.tolist()} are cut off from node 0); allowed: a graph with "
                         "a directed spanning tree for --leader node")
    return Loop(degree, a, np.arange(n), leader)


def _stable_at_zero_delay(loop: Loop, gamma: float) -> bool:
    """tau = 0: s^2 I + gamma s (I + M) + M (both forms), the node loop's s = 0 excluded."""
    n = loop.n
    m = loop.laplacian
    companion = np.block([[np.zeros((n, n)), np.eye(n)], [-m, -gamma * (np.eye(n) + m)]])
    roots = np.linalg.eigvals(companion)
    if loop.leader == "node":
        roots = np.delete(roots, np.argmin(np.abs(roots)))
    return bool(np.all(roots.real < -1e-12))


# --- closed forms ---------------------------------------------------------------------------


def theorem1_bound(eigenvalue: float, gamma: float) -> float:
    """Eq. 18: tau <= arctan((1 + lambda) omega0 gamma / lambda) / omega0, with
    omega0^2 = ((1 + lambda)^2 gamma^2 + sqrt((1 + lambda)^4 gamma^4 + 4 lambda^2)) / 2 (the root
    with the + sign; the - sign gives omega0^2 < 0)."""
    lam = float(eigenvalue)
    if lam <= 0:
        raise ValueError(f"eigenvalue: got {lam}; Eq. 18 holds for nonzero eigenvalues")
    b = (1 + lam) * gamma
    omega0 = math.sqrt((b * b + math.sqrt(b**4 + 4 * lam * lam)) / 2)
    return math.atan(b * omega0 / lam) / omega0


def factor_margin(eigenvalue: complex, gamma: float, degree: float = 0.0) -> float:
    """Exact margin of the factor ``s^2 + d + e^{-tau s} (gamma (1 + lambda) s + lambda - d)``:
    the symmetric form's factor for ``degree = 0``, Eq. 16's on a graph whose running nodes all
    have in-degree ``d``. ``eigenvalue`` may be complex (directed graphs). lambda = 0 is the
    node loop's consensus factor, whose root s = 0 is excluded. Returns 0 if the factor is
    unstable at tau = 0 and ``inf`` if no root ever reaches the imaginary axis."""
    lam, d = complex(eigenvalue), float(degree)
    scale = max(1.0, abs(lam), d)
    zero = abs(lam) <= 1e-12 * scale
    b = gamma * (1 + lam)
    roots0 = np.roots([1.0, b, lam])  # tau = 0
    if zero:
        roots0 = np.delete(roots0, np.argmin(np.abs(roots0)))
    if np.any(roots0.real >= -1e-12):
        return 0.0
    if zero and d == 0.0:
        return math.pi / (2 * gamma)
    if d == 0.0 and abs(lam.imag) <= 1e-12 * scale:
        return theorem1_bound(lam.real, gamma)
    c = lam - d
    poly = [1.0, 0.0, -(2 * d + abs(b) ** 2), -2 * (c * b.conjugate()).imag, d * d - abs(c) ** 2]
    best = math.inf
    for root in np.roots(poly):
        if abs(root.imag) > 1e-6 * max(1.0, abs(root)):
            continue
        w = root.real
        for _ in range(3):  # Newton polish on the real quartic
            value, slope = np.polyval(poly, w), np.polyval(np.polyder(poly), w)
            if slope == 0:
                break
            w -= value / slope
        if abs(w) <= 1e-9 * scale:
            continue  # the consensus root s = 0
        denominator = c + 1j * w * b
        if denominator == 0:
            continue
        z = (w * w - d) / denominator
        tau = ((-math.copysign(1.0, w) * np.angle(z)) % (2 * math.pi)) / abs(w)
        best = min(best, float(tau))
    return best


def symmetric_factor_margin(eigenvalue: complex, gamma: float) -> float:
    """Exact margin of one factor of the symmetric form. For real lambda > 0 this equals
    Eq. 18 (one crossing frequency, crossing towards instability); for lambda = 0 it is
    pi / (2 gamma)."""
    return factor_margin(eigenvalue, gamma, 0.0)


# --- the frequency sweep --------------------------------------------------------------------


def _terms(loop: Loop, gamma: float, form: str):
    """p0, qa, qb with P(omega) = diag(p0 - omega^2), Q(omega) = qa + j omega qb."""
    m = loop.laplacian
    qb = gamma * (np.eye(loop.n) + m)
    if form == "symmetric":
        return np.zeros(loop.n), m.astype(complex), qb
    return loop.degree.copy(), -loop.adjacency.astype(complex), qb


def _nudge(omegas: np.ndarray, p0: np.ndarray) -> np.ndarray:
    """Move frequencies off omega^2 = d_i, where P is singular, by a relative 1e-9."""
    omegas = np.array(omegas, dtype=float)
    gap = np.min(np.abs(p0[None, :] - omegas[:, None] ** 2), axis=1)
    close = gap < 1e-12 * np.maximum(1.0, omegas**2)
    omegas[close] *= 1 + 1e-9
    return omegas


def _z_grid(terms, omegas: np.ndarray, progress: Progress | None = None,
            done: int = 0, total: int = 0) -> np.ndarray:
    """``(len(omegas), n)``: the z with det(P + z Q) = 0 at each frequency (batched)."""
    p0, qa, qb = terms
    n = len(p0)
    omegas = _nudge(omegas, p0)
    chunk = max(1, int(2e7 // (16 * n * n)))
    out = np.empty((len(omegas), n), dtype=complex)
    for start in range(0, len(omegas), chunk):
        w = omegas[start:start + chunk]
        pd = p0[None, :] - w[:, None] ** 2
        mat = (qa[None] + 1j * w[:, None, None] * qb[None]) / pd[:, :, None]
        mu = np.linalg.eigvals(mat)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[start:start + chunk] = np.where(mu == 0, np.inf, -1.0 / mu)
        if progress is not None:
            progress(done + start + len(w), total)
    return out


def _z_at(terms, omega: float) -> np.ndarray:
    """The z at one frequency (as :func:`_z_grid`, so values agree with the grid's)."""
    return _z_grid(terms, np.array([omega]))[0]


def _log_abs(z: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.log(np.abs(z))


def _frequency_bound(loop: Loop, gamma: float, form: str) -> float:
    """An upper bound on every crossing frequency: at a crossing, with |z| = 1 and |v| = 1,
    omega^2 <= |D| + |A| + omega gamma |I + M| (Eq. 16) or |M| + omega gamma |I + M|
    (symmetric); 2-norms bounded by sqrt(|.|_1 |.|_inf)."""
    def norm(x):
        x = np.abs(x)
        return math.sqrt(float(x.sum(axis=0).max()) * float(x.sum(axis=1).max()))

    m = loop.laplacian
    b = gamma * norm(np.eye(loop.n) + m)
    c = (float(np.max(loop.degree)) + norm(loop.adjacency)) if form == "eq16" else norm(m)
    return 1.01 * (b + math.sqrt(b * b + 4 * c)) / 2 + 1e-9


def _crossings(z0: np.ndarray, z1: np.ndarray) -> list[tuple[complex, complex]] | None:
    """Pairs (z at the left end, z at the right end) of the eigenvalues that cross |z| = 1
    over one interval, matched by an assignment among those near the circle; ``None`` when the
    matching does not account for the change in the count inside."""
    g0, g1 = _log_abs(z0), _log_abs(z1)
    change = int(np.sum(g1 < 0)) - int(np.sum(g0 < 0))
    near0 = np.nonzero(np.abs(g0) < 1.0)[0]
    near1 = np.nonzero(np.abs(g1) < 1.5)[0]
    if len(near0) == 0 or len(near1) == 0:
        return None if change else []
    cost = np.abs(z0[near0][:, None] - z1[near1][None, :])
    rows, cols = linear_sum_assignment(cost)
    pairs, net = [], 0
    for r, c in zip(rows, cols, strict=True):
        a, b = near0[r], near1[c]
        if (g0[a] < 0) != (g1[b] < 0):
            pairs.append((z0[a], z1[b]))
            net += 1 if g1[b] < 0 else -1
    return pairs if net == change else None


def exact_margin_sweep(
    adjacency: np.ndarray,
    gamma: float,
    form: str = "eq16",
    leader: str = "exact",
    resolution: float = 0.02,
    progress: Progress | None = None,
) -> float:
    """Smallest delay at which the loop gets a root j omega, omega > 0, by the frequency sweep
    of the module docstring (any graph, either form, either loop). ``resolution`` is the
    relative spacing of the frequency grid. Returns 0 if the loop is unstable without delay and
    ``inf`` if no crossing exists."""
    _check(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    return _sweep(loop, gamma, form, resolution, progress)


def sweep_points(resolution: float = 0.02) -> int:
    """Frequencies on the sweep's grid (three decades at relative spacing ``resolution``)."""
    if not (math.isfinite(resolution) and 0 < resolution <= 0.5):
        raise ValueError(f"resolution: got {resolution!r}; allowed: a relative spacing in "
                         "(0, 0.5]")
    return math.ceil(math.log(1e3) / math.log1p(resolution)) + 1


def _sweep(loop: Loop, gamma: float, form: str, resolution: float = 0.02,
           progress: Progress | None = None) -> float:
    if not _stable_at_zero_delay(loop, gamma):
        return 0.0
    terms = _terms(loop, gamma, form)
    top = _frequency_bound(loop, gamma, form)
    points = sweep_points(resolution)
    omegas = np.geomspace(top * 1e-3, top, points)
    z = _z_grid(terms, omegas, progress, 0, points)

    candidates = []  # (estimated tau, w0, w1, z0, z1)

    def examine(w0, w1, za, zb, depth):
        pairs = _crossings(za, zb)
        if pairs is None and depth < 8:
            inner = np.geomspace(w0, w1, 6)
            zs = np.vstack((za[None], _z_grid(terms, inner[1:-1]), zb[None]))
            for k in range(5):
                if np.sum(_log_abs(zs[k]) < 0) != np.sum(_log_abs(zs[k + 1]) < 0):
                    examine(inner[k], inner[k + 1], zs[k], zs[k + 1], depth + 1)
            return
        for a, b in pairs or []:
            ga, gb = math.log(abs(a)), math.log(abs(b))
            t = ga / (ga - gb)
            w = math.exp(math.log(w0) + t * (math.log(w1) - math.log(w0)))
            phase = np.angle(a) + t * np.angle(b / a)
            candidates.append(((-phase) % (2 * math.pi) / w, w0, w1, a, b))

    inside = np.sum(_log_abs(z) < 0, axis=1)
    for k in np.nonzero(np.diff(inside))[0]:
        examine(omegas[k], omegas[k + 1], z[k], z[k + 1], 0)
    if not candidates:
        return math.inf
    candidates.sort(key=lambda c: c[0])
    best = math.inf
    for estimate, w0, w1, a, b in candidates:
        if estimate > 1.05 * min(best, candidates[0][0]) and estimate * w1 < 2 * math.pi - 0.5:
            continue
        best = min(best, _refine(terms, w0, w1, a, b))
    return best


def _refine(terms, w0: float, w1: float, a: complex, b: complex) -> float:
    """Brent on log|z(omega)| of the eigenvalue tracked from ``a`` (at w0) to ``b`` (at w1)."""
    span = math.log(w1) - math.log(w0)
    ratio = np.log(b / a)

    def tracked(w: float) -> complex:
        predicted = a * np.exp(ratio * (math.log(w) - math.log(w0)) / span)
        zs = _z_at(terms, w)
        return zs[np.argmin(np.abs(zs - predicted))]

    def g(w: float) -> float:
        return math.log(abs(tracked(w)))

    ga, gb = g(w0), g(w1)
    if ga == 0.0 or gb == 0.0 or (ga < 0) == (gb < 0):  # tracking lost: use the estimate
        t = math.log(abs(a)) / (math.log(abs(a)) - math.log(abs(b)))
        w = math.exp(math.log(w0) + t * span)
        zc = tracked(w)
    else:
        w = brentq(g, w0, w1, xtol=1e-14 * w1, rtol=1e-13)
        zc = tracked(w)
    return float((-np.angle(zc)) % (2 * math.pi) / w)


# --- one number, and the whole report -------------------------------------------------------


def delay_margin(adjacency: np.ndarray, gamma: float = 2.0, form: str = "eq16",
                 leader: str = "exact", progress: Progress | None = None) -> float:
    """The exact delay margin (s) of the paper's law on the graph ``adjacency`` (node 0 the
    leader): ``leader="exact"`` the loop the environment simulates, ``"node"`` the paper's
    all-nodes loop; ``form`` "eq16" (as printed) or "symmetric" (Eq. 21-27). Closed form per
    eigenvalue where the loop diagonalises, else the frequency sweep (see the module
    docstring). ``ValueError`` for a graph that the leader does not reach (exact) or a
    disconnected one (node)."""
    _check(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    if form == "symmetric" or loop.regular:
        d = 0.0 if form == "symmetric" else float(loop.degree[0])
        return float(min(factor_margin(lam, gamma, d) for lam in loop.eigenvalues()))
    return float(_sweep(loop, gamma, form, progress=progress))


@dataclass(frozen=True)
class MarginReport:
    """Everything the ``margin`` command prints (JSON keys as the issue names them).

    ``eigenvalues`` are those of M (the grounded Laplacian for ``leader="exact"``, the Laplacian
    for "node"): numbers, or ``[re, im]`` pairs when complex. ``per_eigenvalue`` rows hold the
    eigenvalue, its Eq. 18 bound (real nonzero eigenvalues) and, where the loop diagonalises,
    the factor's exact margin."""

    eigenvalues: list
    theorem1_bound: float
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


def margins(adjacency: np.ndarray, gamma: float = 2.0, form: str = "eq16",
            simulate: bool = True, leader: str = "exact",
            progress: Progress | None = None) -> MarginReport:
    """Theorem 1 bound, exact margin and (optionally) simulated margin of a graph's loop."""
    _check(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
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
    bounds = [r["theorem1_bound"] for r in per if "theorem1_bound" in r]
    if diagonal:
        exact = min(r["exact_margin"] for r in per)
    else:
        exact = _sweep(loop, gamma, form, progress=progress)
    simulated = (simulated_margin(adjacency, gamma, form, exact, leader)
                 if simulate and math.isfinite(exact) and exact > 0 else None)
    return MarginReport([_plain(v) for v in eig], min(bounds) if bounds else math.inf, per,
                        exact, simulated, form, float(gamma), leader)


def stderr_progress(label: str) -> Progress:
    """A :data:`Progress` that rewrites one line on stderr."""
    def report(done: int, total: int) -> None:
        end = "\n" if done >= total else ""
        print(f"\r{label}: {done}/{total} frequencies", end=end, file=sys.stderr, flush=True)
    return report


# --- simulation of the delay equation -------------------------------------------------------


def simulate_growth(adjacency: np.ndarray, gamma: float, form: str, tau: float,
                    duration: float | None = None, step: float | None = None,
                    leader: str = "exact") -> float:
    """Ratio of the error norm over the last tenth of a simulation of the loop's delay equation
    to that over its second tenth: > 1 grows, < 1 decays (``inf`` if it overflows). The norm is
    |(x, v)| of the followers (exact) or of the disagreement (x - mean x, v) (node).

    Heun's method on a grid where tau is a whole number of steps, from a constant initial
    history (random, with the largest eigenvalue's mode weighted). The step and the length scale
    with the fastest mode's frequency,
    omega = gamma (1 + max |lambda|): by default 0.04 / omega (at most 4 ms) and about 130
    periods (at most 80 s, and at least 60 delays), some 20,000 steps.
    """
    _check(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    a, d = loop.adjacency, loop.degree
    n = loop.n
    lap = loop.laplacian
    omega = gamma * (1 + float(np.max(np.abs(loop.eigenvalues()))))
    duration = duration or max(min(80.0, 800.0 / omega), 60.0 * tau)
    step = step or min(0.004, 0.04 / omega)
    steps_per_tau = max(math.ceil(tau / step), 1)
    h = tau / steps_per_tau if tau > 0 else step
    lag = steps_per_tau if tau > 0 else 0
    total = int(duration / h)
    rng = np.random.default_rng(0)
    x = np.zeros((total + 1, n))
    v = np.zeros((total + 1, n))
    x[0] = rng.normal(size=n)
    v[0] = rng.normal(size=n)
    # Weight the mode of the largest eigenvalue, the one that loses stability first, so that
    # its growth shows within the run even on large graphs whose slow modes decay slowly.
    values, vectors = np.linalg.eig(lap)
    top = np.real(vectors[:, np.argmax(np.abs(values))])
    x[0] += 3.0 * math.sqrt(n) * top / max(float(np.linalg.norm(top)), 1e-300)

    def accel(k_now: int, xn: np.ndarray, vn: np.ndarray) -> np.ndarray:
        k_old = max(k_now - lag, 0)
        xd, vd = (x[k_old], v[k_old]) if lag else (xn, vn)
        pos = (lap @ xd) if form == "symmetric" else (d * xn - a @ xd)
        return -gamma * vd - pos - gamma * (lap @ vd)

    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(total):
            a0 = accel(k, x[k], v[k])
            xp, vp = x[k] + h * v[k], v[k] + h * a0
            x[k + 1] = xp  # provisional, so the delayed lookup at k + 1 - lag is defined
            v[k + 1] = vp
            a1 = accel(k + 1, xp, vp)
            x[k + 1] = x[k] + 0.5 * h * (v[k] + vp)
            v[k + 1] = v[k] + 0.5 * h * (a0 + a1)
            if not np.isfinite(v[k + 1, 0]):
                return math.inf
        shift = x.mean(axis=1, keepdims=True) if loop.leader == "node" else 0.0
        size = np.sqrt(np.sum((x - shift) ** 2 + v**2, axis=1))
    tenth = total // 10
    late, early = size[-tenth:].max(), size[tenth:2 * tenth].max()
    return float(late / early) if np.isfinite(late) else math.inf


def simulated_margin(adjacency: np.ndarray, gamma: float, form: str, guess: float,
                     leader: str = "exact", iterations: int = 12) -> float:
    """Bisection on tau between 0.5 and 1.5 times ``guess`` with :func:`simulate_growth`."""
    lo, hi = 0.5 * guess, 1.5 * guess
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if simulate_growth(adjacency, gamma, form, mid, leader=leader) > 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
