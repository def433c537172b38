"""Atomic file writes: a reader never sees a half-written file, a crash never leaves one.

A write that the operating system refuses (a parent that is a file, a read-only folder,
``/proc``, a full disk) raises :class:`~kinverify.errors.WriteError` naming the path and the
reason.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import WriteError

__all__ = ["atomic_write_bytes", "atomic_write_text", "current_umask",
           "os_error_reason"]


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    Only a regular file (or nothing) is replaced: a device (``/dev/null``), a FIFO, a socket or
    a folder at ``path`` is refused, never swapped for a file.
    """
    path = Path(path)
    if str(path).strip() == "" or str(path) == ".":
        raise WriteError(str(path), "an empty path names no file")
    if path.exists() or path.is_symlink():
        target = path.resolve() if path.is_symlink() else path
        if target.exists() and not target.is_file():
            kind = ("a folder" if target.is_dir() else
                    "not a regular file (a device, FIFO or socket)")
            raise WriteError(str(path), f"it is {kind}; kinverify writes regular files only")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise WriteError(str(path), os_error_reason(e, path)) from None
    try:
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise WriteError(str(path), os_error_reason(e, path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def os_error_reason(e: OSError, path: Path) -> str:
    """The OS error in words, naming the offending ancestor when it is not the path itself."""
    for parent in path.parents:
        if parent.is_file():
            return f"{parent} is a file, not a folder"
    reason = e.strerror or type(e).__name__
    culprit = e.filename if isinstance(e.filename, str) else None
    if culprit and Path(culprit) != path and not culprit.startswith(str(path.parent) + "/."):
        reason += f" ({culprit})"
    return reason


def current_umask() -> int:
    """The process's file-mode creation mask."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))
