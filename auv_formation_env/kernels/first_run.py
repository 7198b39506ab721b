"""The first run's compile: whether the kernels a run needs are still to be compiled, and the one
line that long-running commands print on stderr while they are.

numba compiles each kernel on its first call and keeps the machine code in its on-disk cache
(``__pycache__`` beside the kernel modules, or ``$NUMBA_CACHE_DIR``); later processes load it in
well under a second. The cold compile is the numba front end (typing and lowering the lane
kernels), not LLVM: measured on the 2-core machine nearly idle, the first kinematic episode
took 10.3 s cold and 0.7 s warm, the first 6-DoF episode 22.7 s cold and 1.0 s warm (30.6 s
cold at load 2-3, where ``NUMBA_OPT=2`` changed it by 2 s and compiling the helpers apart instead
of inlining them by 3 s).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Iterable
from typing import TextIO

#: The kernel whose cache entry stands for a model's set (its whole step, which compiles its
#: helpers); the point models (kinematic, double integrator, Eq. 29) share one.
MODEL_KERNELS = {"fossen6dof": ("torpedo_step", "step")}
POINT_KERNEL = ("point", "step")
#: Seconds measured for a cold first episode on the 2-core machine (see the module docstring).
COLD_SECONDS = {"fossen6dof": 23, "point": 10}
#: Printed once per process at most.
_announced: set[str] = set()


def _kernel_for(model: str) -> tuple[str, str]:
    return MODEL_KERNELS.get(model, POINT_KERNEL)


def is_cached(module: str, name: str) -> bool:
    """Whether numba's cache holds a compiled ``kernels.<module>.<name>`` for the current source
    (any signature). True where that cannot be told (a numba without this layout), so that an
    unknown state never prints a false notice."""
    try:
        kernel = getattr(importlib.import_module(f"{__package__}.{module}"), name)
        return bool(kernel._cache._cache_file._load_index())
    except Exception:  # numba's cache internals: a private layout, stable since 0.4x
        return True


def cold_models(models: Iterable[str]) -> list[str]:
    """The models among ``models`` (``Scenario.model`` names) whose kernels are not compiled yet
    (the point models share one set), in the order given, without repeats."""
    out: list[str] = []
    for model in models:
        key = "fossen6dof" if model in MODEL_KERNELS else "point"
        if key not in out and not is_cached(*_kernel_for(model)):
            out.append(key)
    return out


def announce(command: str, models: Iterable[str], backend: str,
             stream: TextIO | None = None) -> str | None:
    """Print one line on ``stream`` (stderr) when ``backend`` is numba and the kernels of
    ``models`` are still to be compiled; returns the line (None when nothing was printed). Once
    per process and set of models."""
    if backend != "numba":
        return None
    cold = [m for m in cold_models(models) if m not in _announced]
    if not cold:
        return None
    _announced.update(cold)
    names = " and ".join("6-DoF" if m == "fossen6dof" else "point-model" for m in cold)
    seconds = " and ".join(f"{COLD_SECONDS[m]} s" for m in cold)
    line = (f"{command}: compiling the {names} kernels (first run only: about {seconds} on 2 "
            "cores, then cached by numba)")
    print(line, file=stream if stream is not None else sys.stderr, flush=True)
    return line
