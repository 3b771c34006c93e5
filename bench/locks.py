"""Advisory folder locks: one sweep or corpus run per output folder at a time.

A run holds an exclusive ``flock`` on ``FOLDER/.avatar-bench.lock`` (bench.io.LOCK_FILE) with its
PID written in it; a second run refuses at once with one line naming that PID
(:data:`MSG_LOCKED`) instead of recomputing the same cells or breaking the first one's files.
The lock ends with the process (also on SIGKILL); forked workers drop their copy of it.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from bench.io import LOCK_FILE, OutputError

MSG_LOCKED = ("{path}: another `{command}` (PID {pid}) is writing into this folder; wait for it "
              "or choose another --out")


_HELD: dict[tuple[int, str], int] = {}  # (pid, folder) -> depth of this process's locks
_LOCK_FDS: set[int] = set()  # descriptors of the locks this process holds


def _drop_inherited_locks() -> None:
    """In a forked child (a sweep's worker): close the copies of the parent's lock descriptors,
    so the lock ends with the parent, not with the last worker to die."""
    for fd in list(_LOCK_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _LOCK_FDS.clear()
    _HELD.clear()


os.register_at_fork(after_in_child=_drop_inherited_locks)


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, command: str) -> Iterator[None]:
    """Hold an advisory exclusive lock on ``folder`` for the block, or raise
    :class:`OutputError` naming the PID of the process holding it (:data:`MSG_LOCKED`).
    Re-entrant within one process (a command locks, then the library it calls locks again)."""
    d = Path(folder)
    d.mkdir(parents=True, exist_ok=True)
    key = (os.getpid(), str(d.resolve()))
    if _HELD.get(key):
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    path = d / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    _LOCK_FDS.add(fd)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            pid = os.pread(fd, 64, 0).decode("ascii", "replace").split()
            raise OutputError(MSG_LOCKED.format(path=d, command=command,
                                                pid=pid[0] if pid else "unknown")) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _HELD[key] = 1
        try:
            yield
        finally:
            _HELD.pop(key, None)
    finally:
        if fd in _LOCK_FDS:
            _LOCK_FDS.discard(fd)
            os.close(fd)
