"""The backend setting: ``"numpy"`` (the reference implementation) or ``"numba"`` (compiled
kernels for the per-step path), and the seam between them: every part that has a compiled twin
declares both :class:`Forms` in one place, and :func:`pick` is the one place that tells the
backends apart.

Resolution order: the ``backend=`` keyword of the environment, VecEnv or world constructors;
else the environment variable ``AUV_FORMATION_BACKEND``; else :data:`DEFAULT`. Threads: the
kernels that loop over worlds use ``prange`` only when :func:`threads` > 1, set by
``AUV_FORMATION_THREADS`` (default 1: one thread, so results never depend on scheduling and a
machine shared by several processes is not oversubscribed).
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import os
from dataclasses import dataclass
from typing import Generic, TypeVar

from .validation import InputError

T = TypeVar("T")

BACKENDS = ("numpy", "numba")
#: The numba backend is the default: numba is a core dependency (issue #14); the numpy path is
#: the reference, selected by ``backend="numpy"`` or ``AUV_FORMATION_BACKEND=numpy``.
DEFAULT = "numba"
ENV_VAR = "AUV_FORMATION_BACKEND"
THREADS_VAR = "AUV_FORMATION_THREADS"


def resolve_backend(backend: str | None = None) -> str:
    """The backend to use: the argument, else ``$AUV_FORMATION_BACKEND``, else the default
    (numba, or numpy where numba cannot be found: a platform without its wheels)."""
    source, given = "backend", backend
    if backend is None:
        given, source = os.environ.get(ENV_VAR), ENV_VAR
        if not (given or "").strip():
            return DEFAULT if importlib.util.find_spec("numba") is not None else "numpy"
        backend = given.strip().lower()  # a variable's case and spaces are harmless
    if backend not in BACKENDS:
        raise InputError(f"{source}: got {given!r}; allowed: {', '.join(BACKENDS)}"
                         f"{' (any case)' if source == ENV_VAR else ''}")
    return backend


#: Most kernel threads ``$AUV_FORMATION_THREADS`` may ask for.
MAX_THREADS = 1024


def threads() -> int:
    """Threads for the kernels that run worlds in parallel (``$AUV_FORMATION_THREADS``, 1)."""
    raw = os.environ.get(THREADS_VAR, "1")
    text = raw.strip()
    if not (text.isascii() and text.isdigit() and 1 <= int(text) <= MAX_THREADS):
        raise InputError(f"{THREADS_VAR}: got {raw!r}; allowed: an integer in 1..{MAX_THREADS}")
    return int(text)


# -- the seam: one place where a part's form is chosen ------------------------------------------

#: Parts that ran their numpy form on the numba backend (they have no compiled form), by what
#: they are; each is said once per process (:func:`pick`).
_FALLBACKS: set[str] = set()
_LOG = logging.getLogger("auv_formation_env")


@dataclass(frozen=True)
class Forms(Generic[T]):
    """A part's two forms: ``numpy``, the reference, and ``compiled``, its twin on the numba
    backend, or None (the numpy form then runs on both backends). ``compiled`` is the object
    itself or a ``"module:attribute"`` path, imported only when the numba backend asks for it
    (so the numpy backend never imports numba)."""

    numpy: T
    compiled: T | str | None = None


def load(path: str):
    """The object a ``"package.module:attribute"`` path names."""
    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module), attribute)


def pick(forms: Forms[T], backend: str, what: str) -> T:
    """The form of a part that ``backend`` (a name :func:`resolve_backend` returned) runs: the
    only place a backend is told apart. A part without a compiled form runs its numpy form on
    the numba backend, and says so once (logged at INFO, and listed by :func:`fallbacks`)."""
    if backend not in BACKENDS:
        raise InputError(f"backend: got {backend!r}; allowed: {', '.join(BACKENDS)}")
    if backend == "numpy":
        return forms.numpy
    if forms.compiled is None:
        if what not in _FALLBACKS:
            _FALLBACKS.add(what)
            _LOG.info("%s has no compiled form: its numpy form runs on the numba backend", what)
        return forms.numpy
    return load(forms.compiled) if isinstance(forms.compiled, str) else forms.compiled


def fallbacks() -> tuple[str, ...]:
    """The parts that ran their numpy form on the numba backend so far in this process."""
    return tuple(sorted(_FALLBACKS))
