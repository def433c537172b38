"""An exclusive lock on a file that the operating system releases when its holder dies
(``flock``): no stale lock to clear by hand after a SIGKILL or a power cut.

A holder is the process that *placed* the lock file: it makes the file aside (a temporary
name in the same folder), locks it, writes who it is into it, and only then links it to the
lock's name, which fails if a file is there already. So a lock file is never seen empty or
unlocked by its own holder's doing, and whoever finds the lock taken reads the holder's
description whole. A lock file found unlocked was left by a holder that died: it is removed
(while locked, so no one else can take it meanwhile) and a fresh one placed. The holder
removes its file when the block ends, while still holding it; a process that locked such a
removed file notices (its inode is no longer the name's) and starts again.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

__all__ = ["exclusive_lock"]


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _place(path: Path, holder: str) -> int | None:
    """A fresh lock file at ``path``, locked and describing its holder; its descriptor, or
    None when a file is at ``path`` already."""
    data = holder.encode("utf-8", "replace")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".new", dir=path.parent)
    except OSError:
        fd, tmp = -1, ""
    if fd < 0:   # a folder where no temporary name can be made: the name itself, exclusively
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return None
        fcntl.flock(fd, fcntl.LOCK_EX)       # new: nobody else can hold it
        _write_all(fd, data)
        return fd
    try:
        os.fchmod(fd, 0o644)
        fcntl.flock(fd, fcntl.LOCK_EX)           # new: nobody else can hold it
        _write_all(fd, data)
        try:
            os.link(tmp, path)
        except FileExistsError:
            os.close(fd)
            return None
        except OSError as e:                  # no hard links on this file system
            if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK):
                raise
            os.close(fd)
            Path(tmp).unlink(missing_ok=True)
            tmp = ""
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            fcntl.flock(fd, fcntl.LOCK_EX)
            _write_all(fd, data)
        return fd
    except BaseException:
        with contextlib.suppress(OSError):
            os.close(fd)
        raise
    finally:
        if tmp:
            Path(tmp).unlink(missing_ok=True)


def _is_named(path: Path, fd: int) -> bool:
    try:
        return os.stat(path).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


def _read(fd: int) -> str:
    return os.pread(fd, 4096, 0).decode("utf-8", "replace").strip()


@contextlib.contextmanager
def exclusive_lock(path: Path, busy: Exception | Callable[[str], Exception], *,
                   holder: str = "", wait: bool = False) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` for the block (the file placed, then removed).

    Parameters
    ----------
    path : Path
        The lock file.
    busy : Exception or callable
        Raised when another process holds the lock (a callable is given the holder's
        description, as it wrote it, and returns the exception).
    holder : str
        Who takes the lock (written into the file for whoever finds it taken).
    wait : bool
        Wait for the lock instead of raising ``busy``.

    Raises
    ------
    Exception
        ``busy``, when another process holds the lock and not ``wait``; ``OSError`` when the
        lock file cannot be made.
    """
    while True:
        fd = _place(path, holder)
        if fd is not None:
            break
        try:
            fd = os.open(path, os.O_RDWR)
        except FileNotFoundError:   # its holder removed it meanwhile: place one again
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            text = _read(fd)
            named = _is_named(path, fd)
            os.close(fd)
            if not named:           # read from a file removed meanwhile: look again
                continue
            raise (busy(text) if callable(busy) else busy) from None
        except BaseException:
            os.close(fd)
            raise
        # locked a file that is either removed (its holder ended) or left by a holder that
        # died: remove the latter while holding it, and place a fresh one
        if _is_named(path, fd):
            path.unlink(missing_ok=True)
        os.close(fd)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)   # while still held: nobody can hold a stale one
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
