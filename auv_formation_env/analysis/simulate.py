"""Simulation of the delay equation of either loop, and the margin found by bisection on tau:
an independent check of the closed forms and the sweep.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .loop import check_arguments, closed_loop

# --- simulation of the delay equation -------------------------------------------------------


def simulate_growth(adjacency: np.ndarray, gamma: float, form: str, tau: float,
                    duration: float | None = None, step: float | None = None,
                    leader: str = "exact") -> float:
    """The growth of the error norm over a simulation of the loop's delay equation at its
    fitted exponential rate (:func:`growth_factor`): > 1 grows, < 1 decays (``inf`` if it
    overflows). The norm is |(x, v)| of the followers (exact) or of the disagreement
    (x - mean x, v) (node).

    Heun's method on a grid where tau is a whole number of steps, from a constant initial
    history (random, with the largest eigenvalue's mode weighted). The step and the length scale
    with the fastest mode's frequency,
    omega = gamma (1 + max |lambda|): by default 0.04 / omega (at most 4 ms) and about 130
    periods (at most 80 s, and at least 60 delays), some 20,000 steps.
    """
    check_arguments(gamma, form, leader)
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
    if not np.all(np.isfinite(size)):
        return math.inf
    return growth_factor(size, h)


def growth_factor(size: np.ndarray, h: float, blocks: int = 10) -> float:
    """The growth over the last 80 % of a run at its exponential rate: ``exp(sigma T')``, with
    sigma fitted to the envelope of ``size`` (the maximum over each of ``blocks`` equal blocks
    of the last 80 %) as ``log m = c + sigma t + q log t`` (q >= 0, else q = 0, as a mixture
    of decaying modes would give a q < 0 and a false sigma > 0). The ``q log t`` term takes the
    polynomial factor t^q of a defective eigenvalue (a Jordan block: the directed chain's
    grounded Laplacian is one), which a ratio of two windows counts as growth: there the
    error grows like t^4 e^{sigma t} for tens of seconds below the margin, and the ratio's
    bisection came out 6.4 % low. > 1 grows, < 1 decays."""
    total = len(size) - 1
    start = total // 5
    edges = np.linspace(start, total + 1, blocks + 1).astype(int)
    envelope = np.array([size[a:b].max() for a, b in itertools.pairwise(edges)])
    if np.any(envelope <= 0):
        return 0.0
    t = h * 0.5 * (edges[:-1] + edges[1:])
    design = np.stack((np.ones_like(t), t, np.log(t)), axis=1)
    (_, sigma, q), *_ = np.linalg.lstsq(design, np.log(envelope), rcond=None)
    if q < 0:  # no polynomial growth: a log-convex envelope is decaying modes of many rates
        (_, sigma), *_ = np.linalg.lstsq(design[:, :2], np.log(envelope), rcond=None)
    return float(math.exp(min(sigma * h * (total - start), 700.0)))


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
