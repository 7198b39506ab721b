"""Shared checks of configuration values, one message form for all of them.

Every check raises :class:`InputError` ``("owner.name: got VALUE; allowed: WHAT")`` so a user
reading the error knows the field, what they gave and what would do. ``InputError`` is a
``ValueError``, so ``except ValueError`` still catches it; the command line reports it in one line
with exit status 2, while any other exception (a bug) keeps its traceback. Bottom layer: imports
nothing from the package, so every layer may use it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class InputError(ValueError):
    """Bad input from the user: a configuration field, an argument, a file's content."""


def is_number(value: Any) -> bool:
    """A real number; ``True`` and ``False`` are not (Python counts bools as ints)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def choice(owner: str, name: str, value: Any, allowed) -> None:
    """``value`` is one of ``allowed`` (any iterable of names)."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise InputError(f"{owner}.{name}: got {value!r}; allowed: {', '.join(allowed)}")


def integer(owner: str, name: str, value: Any, low: int, high: int | None = None) -> int:
    """An integer in ``low..high`` (numpy integers accepted; bools and floats are not)."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not (ok and value >= low and (high is None or value <= high)):
        allowed = f"an integer in {low}..{high}" if high is not None else f"an integer >= {low}"
        raise InputError(f"{owner}.{name}: got {value!r}; allowed: {allowed}")
    return int(value)


def positive(owner: str, name: str, value: Any) -> None:
    """A finite number > 0."""
    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise InputError(f"{owner}.{name}: got {value!r}; allowed: a finite number > 0")


def nonneg(owner: str, name: str, value: Any) -> None:
    """A finite number >= 0."""
    if not (is_number(value) and math.isfinite(value) and value >= 0):
        raise InputError(f"{owner}.{name}: got {value!r}; allowed: a finite number >= 0")


def probability(owner: str, name: str, value: Any) -> None:
    """A number in [0, 1]."""
    if not (is_number(value) and 0.0 <= value <= 1.0):
        raise InputError(f"{owner}.{name}: got {value!r}; allowed: a probability in [0, 1]")

