"""Gymnasium's seeding rule for a stream of episodes.

``reset(seed=s)`` plays the episode with seed ``s`` and restarts the stream from ``s``; a later
``reset()`` plays the next episode of that stream, whose seed is drawn from
``numpy.random.default_rng(s)``. Two environments seeded alike therefore stay identical over any
number of later unseeded resets. Without any seed, the stream starts from fresh OS entropy.
"""

from __future__ import annotations

import numpy as np

from ..validation import InputError

#: Episode seeds are integers in [0, 2**63).
SEED_LIMIT = 2**63


def check_seed(seed, name: str = "seed") -> int | None:
    """The seed as an int, or None; ``ValueError`` for anything else."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
            0 <= int(seed) < SEED_LIMIT):
        raise InputError(f"{name}: got {seed!r}; allowed: None or an integer in [0, 2**63)")
    return int(seed)


class SeedStream:
    """Episode seeds of one environment (or one world of a batch); see the module docstring."""

    def __init__(self, seed: int | None = None):
        seed = check_seed(seed)
        self._rng = np.random.default_rng(seed)
        self._first = seed

    def next(self) -> int:
        """The seed of the next episode."""
        if self._first is not None:
            seed, self._first = self._first, None
            return seed
        return int(self._rng.integers(0, SEED_LIMIT))


def world_streams(seed: int | None, worlds: int) -> list[SeedStream]:
    """One stream per world of a batch: world w's first episode is seed + w (SB3's
    ``make_vec_env`` convention), or fresh entropy for each when ``seed`` is None."""
    return [SeedStream(None if seed is None else seed + w) for w in range(worlds)]
