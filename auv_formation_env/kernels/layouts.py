"""Keeping compiled kernels true to the layouts they read.

A kernel's index constants come from the reference's named layouts (``task.observation``,
``task.reward``, ...) as module globals, which numba freezes into the machine code it caches on
disk. Its on-disk cache is keyed on the kernel's own source file only, so a layout changed in
another file would leave a cached kernel with the old offsets. :func:`guard` closes that gap:
each kernel module compiles (or loads from the cache) a function returning the digest of the
constants it was compiled with, and where that differs from the constants now, it empties the
module's cache so that every kernel there compiles afresh with the new ones.
"""

from __future__ import annotations

import hashlib


def digest(*constants) -> int:
    """A 63-bit digest of the constants a kernel module compiles in."""
    text = repr(tuple(constants)).encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little") >> 1


def source_digest(*modules) -> int:
    """A digest of the source files of ``modules``: a kernel that calls (or inlines) another
    module's kernels puts it in its own digest, since numba's cache checks only the caller's
    file."""
    from pathlib import Path

    return digest(*(Path(m.__file__).read_bytes() for m in modules))


def guard(stamp, expected: int, *kernels) -> None:
    """Empty the on-disk caches of ``stamp`` and ``kernels`` where ``stamp()``, a cached
    function returning the digest its module was compiled with, differs from ``expected``."""
    if stamp() == expected:
        return
    for kernel in (stamp, *kernels):
        cache = getattr(kernel, "_cache", None)
        if cache is not None:
            cache.flush()
    stamp.recompile()
