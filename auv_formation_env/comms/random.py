"""Counter-based random numbers: every draw of the channel is a pure function of (world key,
stream, tick, link).

Why not one ``numpy.random.Generator`` per world: drawing from W generators needs a Python loop
over worlds on every tick. A counter-based generator computes all of them in one vectorised
expression, and a world's draws do not depend on which other worlds share its batch, on the
batch's link capacity, or on whether a link happened to send. That is what makes world w of a
batch equal, bit for bit, to the same episode run alone.

The mixer is SplitMix64's output function (Steele, Lea and Flood 2014, "Fast splittable
pseudorandom number generators", OOPSLA), applied twice: once to the counter and once to the
counter's hash plus the key. Keys are 64-bit words drawn from the episode's ``SeedSequence``.
"""

from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
#: Links per world are counted below 2**24 in the counter; ticks above it.
_LINK_BITS = np.uint64(24)
_STREAM_BITS = np.uint64(56)


def mix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser on uint64 arrays (wrapping arithmetic)."""
    z = z ^ (z >> np.uint64(30))
    z = z * _M1
    z = z ^ (z >> np.uint64(27))
    z = z * _M2
    return z ^ (z >> np.uint64(31))


def uniforms(keys: np.ndarray, stream: int, ticks: np.ndarray, count: int) -> np.ndarray:
    """Uniform draws in [0, 1), ``(worlds, count)``: entry (w, l) depends on ``keys[w]``,
    ``stream``, ``ticks[w]`` and ``l`` only.

    Args:
        keys: ``(worlds,)`` uint64 key of each world's stream family.
        stream: a small integer naming the stream (delay, loss switch, loss drop, ...).
        ticks: ``(worlds,)`` integer tick of each world (>= -1).
        count: draws per world (link slots), below 2**24.
    """
    with np.errstate(over="ignore"):
        tick = (np.asarray(ticks, dtype=np.int64) + 1).astype(np.uint64)
        counter = ((np.uint64(stream) << _STREAM_BITS) + (tick << _LINK_BITS))[:, None] \
            + np.arange(count, dtype=np.uint64)[None, :]
        z = mix64(mix64(counter * _GOLDEN) + np.asarray(keys, dtype=np.uint64)[:, None])
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def episode_keys(seed_sequence: np.random.SeedSequence, n: int) -> np.ndarray:
    """``n`` uint64 keys from a ``SeedSequence`` (one per stream family)."""
    return seed_sequence.generate_state(n, dtype=np.uint64)
