"""Closed-form delay margins per factor of a diagonalisable loop: Theorem 1's bound (Eq. 18) and
the exact margin from the quartic in omega (see ``analysis.margins``).
"""

from __future__ import annotations

import math

import numpy as np

from ..validation import InputError

# --- closed forms ---------------------------------------------------------------------------


def theorem1_bound(eigenvalue: float, gamma: float) -> float:
    """Eq. 18: tau <= arctan((1 + lambda) omega0 gamma / lambda) / omega0, with
    omega0^2 = ((1 + lambda)^2 gamma^2 + sqrt((1 + lambda)^4 gamma^4 + 4 lambda^2)) / 2 (the root
    with the + sign; the - sign gives omega0^2 < 0)."""
    lam = float(eigenvalue)
    if lam <= 0:
        raise InputError(f"eigenvalue: got {lam}; Eq. 18 holds for nonzero eigenvalues")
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
