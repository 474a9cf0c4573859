"""One sweep per database at a time: an advisory lock file beside the sweep database.

Two sweeps on one store would both run every open episode (the second's rows are then silently
ignored by ``INSERT OR IGNORE``) and fight over SQLite's write lock. :func:`sweep_lock` takes an
exclusive ``flock`` on ``<db>.lock`` for the whole run and refuses a second taker with a message
naming the owner's pid. The kernel releases the lock when its process dies, however it dies
(``kill -9`` included), so a killed sweep never leaves it stuck; the file itself may stay behind
and means nothing while no process holds it.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from pathlib import Path

from .store import StoreError

#: Lock files this process holds.
_HELD: set[str] = set()


class SweepLocked(StoreError):
    """Another process is running a sweep on this database."""


def lock_path(db_path: Path) -> Path:
    """The lock file of a sweep database."""
    return db_path.with_name(db_path.name + ".lock")


@contextlib.contextmanager
def sweep_lock(db_path: Path) -> Iterator[None]:
    """Hold the database's sweep lock for the ``with`` block, or raise :class:`SweepLocked`."""
    import fcntl

    path = lock_path(db_path)
    held = str(path.resolve())
    if held in _HELD:  # this process holds it already (the CLI around run_sweep): re-entrant
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
            raise SweepLocked(
                f"another sweep is running on {db_path} ({owner}); wait for it to finish "
                "(a rerun then resumes what is left) or give this one another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}, since {time.ctime()}".encode(), 0)
        _HELD.add(held)
        try:
            yield
        finally:
            _HELD.discard(held)
    finally:
        os.close(fd)  # closing the descriptor releases the lock
