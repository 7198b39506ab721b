"""The frequency sweep for loops that do not diagonalise (Eq. 16 on graphs of unequal degrees):
crossings of |z| = 1 tracked across a geometric grid and refined with Brent's method (see
``analysis.margins``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from ..validation import InputError
from .loop import Loop, Progress, check_arguments, closed_loop, stable_at_zero_delay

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
    check_arguments(gamma, form, leader)
    loop = closed_loop(adjacency, leader)
    return sweep_margin(loop, gamma, form, resolution, progress)


def sweep_points(resolution: float = 0.02) -> int:
    """Frequencies on the sweep's grid (three decades at relative spacing ``resolution``)."""
    if not (math.isfinite(resolution) and 0 < resolution <= 0.5):
        raise InputError(f"resolution: got {resolution!r}; allowed: a relative spacing in "
                         "(0, 0.5]")
    return math.ceil(math.log(1e3) / math.log1p(resolution)) + 1


def sweep_margin(loop: Loop, gamma: float, form: str, resolution: float = 0.02,
           progress: Progress | None = None) -> float:
    if not stable_at_zero_delay(loop, gamma):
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
