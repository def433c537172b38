"""An exclusive, non-blocking lock on a file that the operating system releases when its
holder dies (``flock``): no stale lock to clear by hand after a SIGKILL or a power cut.

The lock file is removed when the block ends, while still held; a lock taken meanwhile on a
file so removed is noticed (its inode is no longer the path's) and taken again.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["exclusive_lock"]


@contextlib.contextmanager
def exclusive_lock(path: Path, busy: Exception) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created if missing) for the block.

    Raises
    ------
    Exception
        ``busy``, when another process holds the lock; ``OSError`` when the lock file cannot be
        created.
    """
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise busy from None
        try:   # the file may have been unlinked by a holder ending meanwhile: retry
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)   # while still held: nobody can hold a stale one
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
