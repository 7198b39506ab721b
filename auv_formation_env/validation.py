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



# --- field types: one check for every dataclass section, whatever built it -------------------

_SEQUENCES = (list, tuple, np.ndarray)


def check_field_types(owner: str, obj: Any) -> None:
    """Every field of the dataclass ``obj`` holds a value of its annotated type, or
    :class:`InputError` ``owner.field: got VALUE; allowed: a list of 2 numbers`` (say).

    The one type check of the configuration, run first in each section's ``__post_init__``, so a
    TOML file, a Python keyword and a command-line flag meet the same rule. Annotations of
    ``str``, ``int``, ``float``, ``bool``, ``X | None`` and tuples of them are checked; others (a
    section, a registered model) are the owner's. Lists and arrays become tuples. A bool or a
    float in a number field passes here: the field's own range check names its bounds.
    """
    import dataclasses
    import typing

    hints = _HINTS.get(type(obj))
    if hints is None:
        hints = _HINTS[type(obj)] = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        hint = hints.get(f.name)
        if hint is None or not _checkable(hint):
            continue
        value = getattr(obj, f.name)
        ok, conformed = _conform(value, hint, top=True)
        if not ok:
            raise InputError(f"{owner}.{f.name}: got {_short(value)}; allowed: "
                             f"{_describe(hint)}")
        if conformed is not value:
            object.__setattr__(obj, f.name, conformed)


_HINTS: dict[type, dict] = {}
_SCALARS = {str: ("a string", "strings"), int: ("an integer", "integers"),
            float: ("a number", "numbers"), bool: ("true or false", "true/false values")}


def _checkable(hint: Any) -> bool:
    import typing

    if hint in _SCALARS:
        return True
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple:
        return all(a is Ellipsis or _checkable(a) for a in args)
    if type(None) in args:  # X | None
        return all(a is type(None) or _checkable(a) for a in args)
    return False


def _conform(value: Any, hint: Any, top: bool = False) -> tuple[bool, Any]:
    """(whether ``value`` fits ``hint``, the value with its lists as tuples)."""
    import typing

    if hint is str:
        return isinstance(value, str), value
    if hint is bool:
        return isinstance(value, (bool, np.bool_)), bool(value) if isinstance(
            value, (bool, np.bool_)) else value
    if hint in (int, float):  # at the top a bool passes to the field's own range check
        return is_number(value) or (top and isinstance(value, (bool, np.bool_))), value
    args = typing.get_args(hint)
    if typing.get_origin(hint) is not tuple:  # X | None
        if value is None:
            return True, None
        return _conform(value, next(a for a in args if a is not type(None)), top)
    if not isinstance(value, _SEQUENCES) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return False, value
    items = list(value)
    kinds = [args[0]] * len(items) if len(args) == 2 and args[1] is Ellipsis else list(args)
    if len(kinds) != len(items):
        return False, value
    out = []
    for item, kind in zip(items, kinds, strict=True):
        ok, item = _conform(item, kind)
        if not ok:
            return False, value
        out.append(item)
    return True, tuple(out)


def _describe(hint: Any, plural: bool = False) -> str:
    """``hint`` in words: ``a list of 3 numbers``, ``a list of strings``, ``a number or none``."""
    import typing

    if hint in _SCALARS:
        return _SCALARS[hint][plural]
    args = typing.get_args(hint)
    if typing.get_origin(hint) is not tuple:
        inner = next(a for a in args if a is not type(None))
        return f"{_describe(inner, plural)} or none"
    lists = "lists" if plural else "a list"
    if len(args) == 2 and args[1] is Ellipsis:
        return f"{lists} of {_describe(args[0], True)}"
    if len(set(args)) == 1:
        return f"{lists} of {len(args)} {_describe(args[0], True)}"
    return f"{lists} of " + ", ".join(_describe(a) for a in args)


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (a long list is named, not printed)."""
    text = repr(_as_lists(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _as_lists(value: Any) -> Any:
    """Tuples and arrays as lists, the way a TOML file writes them."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, list)):
        return [_as_lists(v) for v in value]
    return value
