"""Cross-flow drag of the hull by strip theory (Fossen 2021, §8.4.2): the exact integrals of
``|v + x r| (v + x r)`` over the hull (piecewise polynomial), or the handbook file's 21-node sum.
"""

from __future__ import annotations

import numpy as np

from .fossen6dof_params import Fossen6DofParams


def cross_flow_integrals(
    v: np.ndarray, r: np.ndarray, length: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact strip-theory integrals over the hull x in [-L/2, L/2] of the local cross-flow speed
    s(x) = v + x r: ``F = int |s| s dx`` and ``N = int x |s| s dx``.

    The integrand is piecewise polynomial in x, so the integrals have closed forms; this is the
    limit of Fossen's strip sum (20 strips) as the strips shrink, at a fraction of its cost.
    Without a sign change along the hull: ``F = sgn (v^2 L + r^2 L^3 / 12)``,
    ``N = sgn v r L^3 / 6``. With one (``|r| L / 2 > |v|``), with antiderivatives
    G(s) = |s| s^2 / 3 and H(s) = |s| s^3 / 4 between s_b = v - r L/2 and s_a = v + r L/2:
    ``F = (G(s_a) - G(s_b)) / r`` and ``N = (H(s_a) - H(s_b) - v (G(s_a) - G(s_b))) / r^2``.
    """
    half = 0.5 * length
    rh = r * half
    sa, sb = v + rh, v - rh
    crossing = np.abs(rh) > np.abs(v)
    if not crossing.any():  # the common case under way: one sign along the whole hull
        sgn_l = np.sign(v) * length
        return sgn_l * (v * v + rh * rh / 3.0), sgn_l * v * rh * length / 3.0
    sgn_l = np.sign(v) * length
    f_plain = sgn_l * (v * v + rh * rh / 3.0)
    n_plain = sgn_l * v * rh * length / 3.0
    r_safe = np.where(crossing, r, 1.0)
    abs_a_a2, abs_b_b2 = np.abs(sa) * sa * sa, np.abs(sb) * sb * sb
    dg = (abs_a_a2 - abs_b_b2) / 3.0
    dh = (abs_a_a2 * sa - abs_b_b2 * sb) / 4.0
    f_cross = dg / r_safe
    n_cross = (dh - v * dg) / (r_safe * r_safe)
    return np.where(crossing, f_cross, f_plain), np.where(crossing, n_cross, n_plain)


#: Fossen's strip sum: 21 nodes from -L/2 to L/2 in steps of L/20, each weighted L/20.
STRIP_NODES = np.linspace(-0.5, 0.5, 21)
STRIP_WEIGHT = 1.0 / 20.0


def cross_flow_strips(
    v: np.ndarray, r: np.ndarray, length: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The strip sums of Fossen's remus100 file (``crossFlowDrag``, 20 strips, 21 nodes):
    ``F = dx sum |s_k| s_k`` and ``N = dx sum x_k |s_k| s_k`` with s_k = v + x_k r,
    x_k = -L/2 + k dx, dx = L/20, k = 0..20.

    Both end nodes are weighted in full, so against :func:`cross_flow_integrals` the sum gives
    5 % more sway force for a pure sway velocity (21/20) and 21 % more yaw moment for a pure yaw
    rate (sum |x_k|^3 dx = 0.0378 L^4 against the integral's L^4 / 32).
    """
    x = length[:, None] * STRIP_NODES  # (agents, 21)
    s = v[..., None] + x * r[..., None]
    f = np.abs(s) * s
    dx = length * STRIP_WEIGHT
    return dx * f.sum(axis=-1), dx * (x * f).sum(axis=-1)


def cross_flow(v: np.ndarray, r: np.ndarray, params: Fossen6DofParams):
    """The cross-flow integrals ``(F, N)`` of each agent by its ``crossflow`` choice."""
    mode = params.crossflow_mode
    if mode == "exact":
        return cross_flow_integrals(v, r, params.hull_length)
    strips = cross_flow_strips(v, r, params.hull_length)
    if mode == "strips":
        return strips
    exact = cross_flow_integrals(v, r, params.hull_length)
    pick = params.crossflow_strips
    return np.where(pick, strips[0], exact[0]), np.where(pick, strips[1], exact[1])
