"""Pickling a world whose parts hold compiled kernels (the numba backend).

The compiled fleet, task and channel keep references to kernel modules and to numba dispatchers
(``self._kernel = torpedo_step``); modules cannot be pickled, and a dispatcher pickles as its
source, to be compiled again in the receiving process. :func:`dumps` writes every module and
every module-level function or dispatcher as its import path instead, and :func:`loads` imports
them again, so the loaded world is re-bound to the kernels of the process that loads it (their
on-disk cache included). Used by :class:`~.world.BatchedWorld`'s ``__getstate__``, so pickle,
``copy.deepcopy`` and a subprocess all take this path.
"""

from __future__ import annotations

import importlib
import io
import pickle
import types
from typing import Any


def _import_path(obj: Any) -> tuple[str, ...] | None:
    if isinstance(obj, types.ModuleType):
        return ("module", obj.__name__)
    if type(obj).__module__.startswith("numba"):  # a dispatcher: by its module-level name
        module, name = getattr(obj, "__module__", None), getattr(obj, "__name__", None)
        if module and name and getattr(importlib.import_module(module), name, None) is obj:
            return ("global", module, name)
    return None


class _Pickler(pickle.Pickler):
    def persistent_id(self, obj: Any):
        return _import_path(obj)


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        kind, module, *name = pid
        loaded = importlib.import_module(module)
        return getattr(loaded, name[0]) if kind == "global" else loaded


def dumps(obj: Any) -> bytes:
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buffer.getvalue()


def loads(data: bytes) -> Any:
    return _Unpickler(io.BytesIO(data)).load()
