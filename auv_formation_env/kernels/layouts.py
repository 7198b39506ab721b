"""Keeping compiled kernels true to the layouts they read.

A kernel's index constants come from the reference's named layouts (``task.observation``,
``task.reward``, ``dynamics``) as module globals, which numba freezes into the machine code it
caches on disk. Its on-disk cache is keyed on the kernel's own source file only, so a layout
changed in another file (or a kernel it inlines, changed in another module) would leave a cached
kernel with the old offsets. :func:`guard` closes that gap without compiling anything: beside
the module's cache it keeps a stamp file with the digest of the constants the cache was made
with, and where the stamp differs from today's digest (or is missing) it empties the cache of
the module's kernels, so that they compile afresh, and writes the new stamp.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def digest(*constants) -> int:
    """A 63-bit digest of the constants a kernel module compiles in."""
    text = repr(tuple(constants)).encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little") >> 1


def source_digest(*modules) -> int:
    """A digest of the source files of ``modules``: a kernel that calls (or inlines) another
    module's kernels puts it in its own digest, since numba's cache checks only the caller's
    file."""
    return digest(*(Path(m.__file__).read_bytes() for m in modules))


def stamp_path(kernel) -> Path | None:
    """The stamp file of ``kernel``'s module, beside numba's cache of it (None: not cached)."""
    cache = getattr(kernel, "_cache", None)
    where = getattr(cache, "_cache_path", None)
    if where is None:
        return None
    return Path(where) / f"{kernel.py_func.__module__}.layout-digest"


def guard(expected: int, *kernels) -> None:
    """Empty the on-disk caches of ``kernels`` (one module's) unless their stamp file holds
    ``expected``; then write it. Nothing is compiled; a cache folder that cannot be written
    leaves numba to compile in memory, as it does anyway there."""
    path = stamp_path(kernels[0])
    if path is None:
        return
    try:
        if path.read_text().strip() == str(expected):
            return
    except OSError:
        pass  # no stamp: a cache made before the stamps, or none yet
    for kernel in kernels:
        cache = getattr(kernel, "_cache", None)
        if cache is not None:
            cache.flush()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
        partial.write_text(f"{expected}\n")
        os.replace(partial, path)
    except OSError:
        pass
