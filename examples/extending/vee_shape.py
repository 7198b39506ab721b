"""A formation shape, added as a user adds one: a V with its point at the leader and its arms
swept back 30 degrees from abeam.

A shape is a function ``(n, spacing, depth_spacing) -> (n, 3)`` offsets in the leader frame
(ahead, starboard, down; m) and one ``register_shape`` line; the agreement tests run it on
both backends (``tests/kernels/test_agreement_over_registries.py`` loads every file of this
folder).
"""

import numpy as np

from auv_formation_env.task.formation import register_shape

SWEEP = np.radians(30.0)  # rad, each arm's angle aft of abeam


def vee(n, spacing, depth_spacing):
    """Followers alternate starboard and port, k-th pair k spacings out along its arm."""
    k = np.arange(n)
    rank, side = k // 2 + 1, np.where(k % 2 == 0, 1.0, -1.0)
    out = np.zeros((n, 3))
    out[:, 0] = -rank * spacing * np.sin(SWEEP)
    out[:, 1] = side * rank * spacing * np.cos(SWEEP)
    return out


register_shape("vee", vee)
