"""The backend setting: ``"numpy"`` (the reference implementation) or ``"numba"`` (compiled
kernels for the per-step path).

Resolution order: the ``backend=`` keyword of the environment, VecEnv or world constructors;
else the environment variable ``AUV_FORMATION_BACKEND``; else :data:`DEFAULT`. Threads: the
kernels that loop over worlds use ``prange`` only when :func:`threads` > 1, set by
``AUV_FORMATION_THREADS`` (default 1: one thread, so results never depend on scheduling and a
machine shared by several processes is not oversubscribed).
"""

from __future__ import annotations

import importlib.util
import os

from ..validation import InputError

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
