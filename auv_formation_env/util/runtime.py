"""Process-level settings: memory the batched simulator benefits from (applied only on request),
and workers that end with their parent (:func:`die_with_parent`).

glibc returns freed heap memory to the OS once more than ``M_TRIM_THRESHOLD`` (128 KiB by default)
lies free at the top of the heap. One 6-DoF derivative at 4,096 vehicles makes a few hundred
32 KiB temporaries; freeing them all trims the heap, and the next call page-faults the memory back,
about 1,100 minor faults per call on the development machine, which made it ~10x slower than the
arithmetic. :func:`keep_freed_memory` raises the thresholds so freed memory is reused instead. It
changes only when memory goes back to the OS, never a result. The benchmark scripts and the command
line call it; set ``AUV_FORMATION_KEEP_FREED_MEMORY=0`` to opt out. It is a no-op off glibc.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

_M_TRIM_THRESHOLD = -1  # glibc malloc.h
_M_MMAP_THRESHOLD = -3
_KEEP_BYTES = 256 * 1024 * 1024  # keep up to 256 MiB of freed heap
_MMAP_BYTES = 32 * 1024 * 1024  # glibc's largest dynamic mmap threshold

_applied = False


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed memory for reuse; returns True if the setting was applied."""
    global _applied
    if _applied:
        return True
    if os.environ.get("AUV_FORMATION_KEEP_FREED_MEMORY", "1") == "0":
        return False
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _applied = bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, _KEEP_BYTES)
    )
    return _applied


_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: Seconds between a worker's looks at its parent where the kernel cannot tell it (not Linux).
PARENT_POLL_S = 1.0


def die_with_parent(parent: int) -> None:
    """End this process when ``parent`` ends, however it ends (SIGTERM, SIGKILL, SIGHUP, the
    OOM killer), so worker processes are never left running orphaned.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    elsewhere a daemon thread checks every :data:`PARENT_POLL_S` whether the parent is still
    this process's parent. Either way, a parent already gone is seen at once."""
    import signal
    import sys
    import threading
    import time

    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    else:
        armed = False
    if _parent_gone(parent):  # it died before the kernel was asked
        os._exit(1)
    if armed:
        return

    def watch() -> None:
        while not _parent_gone(parent):
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _parent_gone(parent: int) -> bool:
    """``parent`` has ended: this process was handed to another parent, and ``parent`` no longer
    runs. (A forkserver or spawn start method gives another parent while ``parent`` lives; with
    fork, a parent killed before this look is seen by its pid.)"""
    if os.getppid() == parent:
        return False
    try:
        os.kill(parent, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False
