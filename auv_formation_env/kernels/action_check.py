"""The action check (:func:`auv_formation_env.core.fleet.check_actions`), compiled: one pass that
finds the first non-finite action and writes the actions clipped to [-1, 1]."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def clip_finite(actions, out):
    """``out`` = ``actions`` ``(worlds, agents, 3)`` clipped to [-1, 1]; returns the flat index
    ``world * agents + agent`` of the first agent with a NaN or infinite entry, or -1."""
    worlds, agents, width = actions.shape
    for b in range(worlds):
        for a in range(agents):
            for i in range(width):
                value = actions[b, a, i]
                if not abs(value) < float("inf"):  # NaN and +-inf
                    return b * agents + a
                out[b, a, i] = min(max(value, -1.0), 1.0)
    return -1
