"""Delay margins of the paper's consensus law on the double integrator (Chen et al. 2022, §3.1).

The closed loop analysed is the paper's: every node of the graph runs the law, in error
coordinates (Eq. 19-22), with one constant delay tau on every link. Per axis, with L = D - A:

- ``form="symmetric"`` (the proof's Eq. 20-21): s^2 x + e^{-tau s} (L x + gamma s (I + L) x) = 0.
  It diagonalises: per Laplacian eigenvalue lambda the factor is
  s^2 + e^{-tau s} (gamma (1 + lambda) s + lambda), and for lambda = 0 the factor
  s (s + gamma e^{-tau s}) that the paper's Eq. 27 drops.
- ``form="eq16"`` (Eq. 16 as printed: own *current* position against the neighbour's delayed one):
  Delta(s) = s^2 I + D - e^{-tau s} A + gamma s e^{-tau s} (I + L), which does not diagonalise.

The root s = 0 with eigenvector 1 (a common shift of every position error) is the consensus mode
and is excluded. The **Theorem 1 bound** is Eq. 18 per nonzero eigenvalue. The **exact margin**
is the smallest tau > 0 at which a root of the full characteristic equation reaches the imaginary
axis at some omega > 0: for the symmetric form from each factor in closed form (the lambda = 0
factor crosses at omega = gamma, tau = pi / (2 gamma)); for either form by a frequency sweep. At
each omega, det(P + z Q) = 0 with z = e^{-j omega tau} is a generalised eigenvalue problem; where an
eigenvalue z has |z| = 1 the loop has a root j omega at tau = -arg(z) / omega (mod 2 pi / omega).
Sign changes of |z| - 1 along a fine omega grid are refined with Brent's method. The **simulated
margin** bisects on tau with a direct simulation of the delay equation (:func:`simulate_growth`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigvals
from scipy.optimize import brentq

FORMS = ("eq16", "symmetric")


def _check(gamma: float, form: str) -> None:
    if not (math.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: got {gamma!r}; allowed: a finite gain > 0")
    if form not in FORMS:
        raise ValueError(f"form: got {form!r}; allowed: {', '.join(FORMS)}")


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


def symmetric_factor_margin(eigenvalue: float, gamma: float) -> float:
    """Exact margin of one factor of the symmetric form. For lambda > 0 this equals Eq. 18 (one
    crossing frequency, crossing towards instability); for lambda = 0 it is pi / (2 gamma)."""
    if eigenvalue <= 1e-12:
        return math.pi / (2 * gamma)
    return theorem1_bound(eigenvalue, gamma)


def _pencil(adjacency: np.ndarray, gamma: float, form: str, omega: float):
    """P and Q with Delta(j omega) = P + e^{-j omega tau} Q."""
    a = np.asarray(adjacency, dtype=float)
    n = len(a)
    d = np.diag(a.sum(axis=1))
    lap = d - a
    eye = np.eye(n)
    jw = 1j * omega
    if form == "symmetric":
        return jw * jw * eye, lap + gamma * jw * (eye + lap)
    return jw * jw * eye + d, -a + gamma * jw * (eye + lap)


def _crossings_at(adjacency, gamma, form, omega) -> np.ndarray:
    p, q = _pencil(adjacency, gamma, form, omega)
    z = eigvals(p, -q)  # det(P + z Q) = 0  <=>  P v = z (-Q) v
    return z[np.isfinite(z)]


def exact_margin_sweep(
    adjacency: np.ndarray,
    gamma: float,
    form: str = "eq16",
    omega_max: float | None = None,
    points: int = 4000,
) -> float:
    """Smallest delay at which the loop gets a root j omega, omega > 0 (see the module docstring).

    Returns ``inf`` if no crossing exists below ``omega_max`` (default: well above every
    eigenvalue-driven frequency).
    """
    _check(gamma, form)
    a = np.asarray(adjacency, dtype=float)
    lam_max = float(np.max(np.linalg.eigvalsh((np.diag(a.sum(1)) - a + (np.diag(a.sum(1)) - a).T)
                                              / 2)))
    omega_max = omega_max or 4.0 * (1 + lam_max) * gamma + 10.0
    omegas = np.geomspace(1e-4, omega_max, points)

    def residuals(omega: float) -> np.ndarray:
        return np.sort(np.abs(_crossings_at(a, gamma, form, omega)) - 1.0)

    best = math.inf
    previous = residuals(omegas[0])
    for w0, w1 in itertools.pairwise(omegas):
        current = residuals(w1)
        k = min(len(previous), len(current))
        for idx in np.nonzero(np.sign(previous[:k]) != np.sign(current[:k]))[0]:
            root = brentq(lambda w, i=idx: residuals(w)[i], w0, w1, xtol=1e-13)
            z = _crossings_at(a, gamma, form, root)
            zc = z[np.argmin(np.abs(np.abs(z) - 1.0))]
            tau = (-np.angle(zc)) % (2 * np.pi) / root
            best = min(best, tau)
        previous = current
    return best


@dataclass(frozen=True)
class MarginReport:
    """Everything the ``margin`` command prints (JSON keys as the issue names them)."""

    eigenvalues: list[float]
    theorem1_bound: float
    per_eigenvalue: list[dict]
    exact_margin: float
    simulated_margin: float | None
    form: str
    gamma: float


def margins(adjacency: np.ndarray, gamma: float = 2.0, form: str = "eq16",
            simulate: bool = True) -> MarginReport:
    """Theorem 1 bound, exact margin and (optionally) simulated margin of a graph."""
    _check(gamma, form)
    a = np.asarray(adjacency, dtype=float)
    lap = np.diag(a.sum(axis=1)) - a
    eig = np.sort(np.linalg.eigvals(lap).real)
    eig[np.abs(eig) < 1e-12] = 0.0
    per = []
    for lam in eig:
        row = {"eigenvalue": float(lam)}
        if lam > 1e-9:
            row["theorem1_bound"] = theorem1_bound(lam, gamma)
        if form == "symmetric":
            row["exact_margin"] = symmetric_factor_margin(lam, gamma)
        per.append(row)
    bounds = [r["theorem1_bound"] for r in per if "theorem1_bound" in r]
    exact = exact_margin_sweep(a, gamma, form)
    if form == "symmetric":
        exact = min(exact, min(r["exact_margin"] for r in per))
    simulated = simulated_margin(a, gamma, form, exact) if simulate and math.isfinite(exact) \
        else None
    return MarginReport([float(v) for v in eig], min(bounds) if bounds else math.inf, per, exact,
                        simulated, form, gamma)


def simulate_growth(adjacency: np.ndarray, gamma: float, form: str, tau: float,
                    duration: float | None = None, step: float | None = None) -> float:
    """Ratio of the disagreement norm |(x - mean x, v)| over the last tenth of a simulation of the
    delay equation to that over its second tenth: > 1 grows, < 1 decays.

    Heun's method on a grid where tau is a whole number of steps, from a constant initial history.
    """
    a = np.asarray(adjacency, dtype=float)
    n = len(a)
    d = a.sum(axis=1)
    lap = np.diag(d) - a
    # A few hundred periods of the slowest mode and at least ~50 of the delay itself.
    duration = duration or max(80.0, 60.0 * tau)
    steps_per_tau = max(math.ceil(tau / (step or 0.004)), 1)
    h = tau / steps_per_tau if tau > 0 else (step or 0.004)
    lag = steps_per_tau if tau > 0 else 0
    total = int(duration / h)
    rng = np.random.default_rng(0)
    x = np.zeros((total + 1, n))
    v = np.zeros((total + 1, n))
    x[0] = rng.normal(size=n)
    v[0] = rng.normal(size=n)

    def accel(k_now: int, xn: np.ndarray, vn: np.ndarray) -> np.ndarray:
        k_old = max(k_now - lag, 0)
        xd, vd = (x[k_old], v[k_old]) if lag else (xn, vn)
        pos = (lap @ xd) if form == "symmetric" else (d * xn - a @ xd)
        return -gamma * vd - pos - gamma * (lap @ vd)

    for k in range(total):
        a0 = accel(k, x[k], v[k])
        xp, vp = x[k] + h * v[k], v[k] + h * a0
        x[k + 1] = xp  # provisional, so the delayed lookup at k + 1 - lag is defined
        v[k + 1] = vp
        a1 = accel(k + 1, xp, vp)
        x[k + 1] = x[k] + 0.5 * h * (v[k] + vp)
        v[k + 1] = v[k] + 0.5 * h * (a0 + a1)
    disagreement = np.sqrt(np.sum((x - x.mean(axis=1, keepdims=True)) ** 2 + v**2, axis=1))
    tenth = total // 10
    return float(disagreement[-tenth:].max() / disagreement[tenth:2 * tenth].max())


def simulated_margin(adjacency: np.ndarray, gamma: float, form: str, guess: float,
                     iterations: int = 12) -> float:
    """Bisection on tau between 0.5 and 1.5 times ``guess`` with :func:`simulate_growth`."""
    lo, hi = 0.5 * guess, 1.5 * guess
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if simulate_growth(adjacency, gamma, form, mid) > 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
