"""A folder lock: one writer of a folder at a time, refused in one line naming the holder.

Where ``fcntl`` exists (Linux, macOS) the lock is an ``flock`` on a file in the folder, which the
kernel releases when its holder dies however it dies, so a lock left by a killed run is taken over
at once; the file holds the holder's pid for the message. Elsewhere the file is created
exclusively and holds the pid; a file whose pid no longer runs is stale and taken over.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None


class FolderBusy(OSError):
    """Another process holds the folder's lock."""

    def __init__(self, folder: Path, holder: str, flag: str):
        super().__init__(f"{flag}: {folder} is in use by another sweep (pid {holder}, which "
                         f"holds {folder / LOCK_NAME}); allowed: one sweep per folder at a time "
                         f"(wait for pid {holder} to end, or another {flag})")
        self.holder = holder


#: The lock file's name inside the folder (removed when the lock is released).
LOCK_NAME = ".evaluate.lock"


def _holder(path: Path) -> str:
    try:
        return path.read_text(encoding="ascii", errors="replace").strip() or "unknown"
    except OSError:
        return "unknown"


def _alive(pid: str) -> bool:
    try:
        os.kill(int(pid), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def check_free(folder: Path, flag: str = "--out") -> None:
    """Raise :class:`FolderBusy` if another process holds ``folder``'s lock now (creates
    nothing: a look before the checks that would otherwise report the other's files)."""
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        if fcntl is None:  # pragma: no cover - Windows
            busy = _alive(_holder(path))
        else:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                busy = False
            except BlockingIOError:
                busy = True
    finally:
        os.close(fd)  # releases a lock taken for the look
    if busy:
        raise FolderBusy(folder, _holder(path), flag)


@contextlib.contextmanager
def folder_lock(folder: Path, flag: str = "--out") -> Iterator[None]:
    """Hold ``folder``'s lock for the ``with`` block, or raise :class:`FolderBusy`."""
    path = folder / LOCK_NAME
    if fcntl is None:  # pragma: no cover - Windows
        fd = _exclusive(path, folder, flag)
    else:
        fd = _flock(path, folder, flag)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            path.unlink()  # before the unlock: a waiter that opened it retries (see _flock)
        os.close(fd)


def _flock(path: Path, folder: Path, flag: str) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderBusy(folder, _holder(path), flag) from None
        # The holder may have unlinked the file between our open and our lock: ours is then a
        # lock on a file no one else will open, so open the path again.
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _exclusive(path: Path, folder: Path, flag: str) -> int:  # pragma: no cover - Windows
    for _ in range(2):
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if _alive(holder):
                raise FolderBusy(folder, holder, flag) from None
            with contextlib.suppress(FileNotFoundError):
                path.unlink()  # stale: its holder is gone
    raise FolderBusy(folder, _holder(path), flag)
