"""Atomic file writes: a reader never sees a half-written file, a crash never leaves one.

A write that the operating system refuses (a parent that is a file, a read-only folder,
``/proc``, a full disk) raises :class:`~kinverify.errors.WriteError` naming the path and the
reason. :func:`check_output_file` and :func:`check_output_folder` say so before any work: the
command line checks every output path with them as it parses its options (a run refused at
its end, after the analysis, would have wasted it), and a job checks its own.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

from .errors import WriteError

__all__ = ["MAX_INPUT_BYTES", "atomic_write_bytes", "atomic_write_text", "check_output_file",
           "check_output_folder", "check_writable_place", "current_umask", "not_a_regular_file",
           "os_error_reason", "read_input"]


#: The largest input file read (a campaign of 10^7 observations is about 750 MB of CSV).
MAX_INPUT_BYTES = 4 * 1024**3

#: What a path that is not a regular file is, by its mode (os.stat's S_IFMT bits).
_KINDS = ((stat.S_ISFIFO, "a FIFO (a named pipe: opening it waits for a writer)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def not_a_regular_file(path: str | Path) -> OSError | None:
    """Why ``path`` is not an input file kinverify reads, found by ``os.stat`` alone (never by
    opening it: opening a FIFO with no writer blocks): a folder, a FIFO, a device or a socket.

    Every input path is checked with it before anything opens or hashes it (:func:`read_input`,
    and the command line's input paths as they are parsed). None for a regular file, and for a
    path ``os.stat`` cannot see (missing, denied): the reader's open then says why.
    """
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):   # missing, denied, a NUL in the name
        return None
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return IsADirectoryError(errno.EISDIR, "it is a folder, not a file", str(path))
    kind = next((what for test, what in _KINDS if test(mode)), "of an unknown kind")
    return OSError(errno.EINVAL, f"not a regular file: it is {kind}", str(path))


def read_input(path: str | Path) -> bytes:
    """The bytes of an input file, refusing what is not one (:func:`not_a_regular_file`: a
    FIFO, which would block, a device, a socket or a folder) before opening it, and a file too
    large to hold.

    Raises
    ------
    OSError
        With ``strerror`` in words (callers turn it into their own error naming the file);
        also for a path that is not a text or a pathlib.Path, or an empty text.
    """
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike):
        shown = repr(path) if len(repr(path)) <= 60 else repr(path)[:57] + "..."
        raise OSError(errno.EINVAL, f"a file's path is a text or a pathlib.Path, not "
                                    f"{type(path).__name__} {shown}", shown)
    if isinstance(path, str) and not path.strip():
        raise OSError(errno.EINVAL, "an empty path names no file", path)
    p = Path(path)
    problem = not_a_regular_file(p)
    if problem is not None:
        raise problem
    try:
        st = p.stat()
    except OSError:
        return p.read_bytes()   # raises the operating system's own reason (missing, denied)
    if st.st_size > MAX_INPUT_BYTES:
        raise OSError(errno.EFBIG, f"{st.st_size / 1e9:.1f} GB, more than the "
                                   f"{MAX_INPUT_BYTES / 1e9:.1f} GB kinverify reads", str(p))
    try:
        return p.read_bytes()
    except MemoryError:
        raise OSError(errno.ENOMEM, "too large to read into this machine's memory",
                      str(p)) from None


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    Only a regular file (or nothing) is replaced: a device (``/dev/null``), a FIFO, a socket or
    a folder at ``path`` is refused, never swapped for a file.
    """
    path = Path(path)
    _refuse_non_file(path)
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


def _refuse_non_file(path: Path) -> None:
    """Refuse an empty path, and a path that is something other than a regular file (a folder,
    a device, a FIFO, a socket), which a write would not replace."""
    if str(path).strip() == "" or str(path) == ".":
        raise WriteError(str(path), "an empty path names no file")
    if path.exists() or path.is_symlink():
        target = path.resolve() if path.is_symlink() else path
        if target.exists() and not target.is_file():
            kind = ("a folder" if target.is_dir() else
                    "not a regular file (a device, FIFO or socket)")
            raise WriteError(str(path), f"it is {kind}; kinverify writes regular files only")


def check_writable_place(path: str | Path, shown: str | None = None, *,
                         inside: bool = False) -> None:
    """Refuse before any work a ``path`` (a file or a folder) that cannot be made where it is:
    an ancestor that is a file, or a nearest existing folder in which no file can be created
    (read-only, ``/proc``, ``/sys``). Found by creating and removing an empty file there:
    what a write would do first. Nothing is left behind and no folder is made. ``inside``:
    ``path`` is a folder that files are written into (when it exists, the file is tried
    there, not beside it).

    Raises
    ------
    WriteError
        Naming ``shown`` (default: ``path``) and the reason.
    """
    path = Path(path)
    shown = str(path) if shown is None else shown
    folder = path if inside and path.is_dir() else path.parent
    while not folder.exists() and not folder.is_symlink() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise WriteError(shown, f"{folder} is a file, not a folder" if folder.is_file() else
                         f"{folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".kinverify-probe-", suffix=".tmp", dir=folder)
    except OSError as e:
        raise WriteError(shown, f"no file can be made in {folder} "
                                f"({e.strerror or type(e).__name__})") from None
    os.close(fd)
    Path(probe).unlink(missing_ok=True)


def check_output_file(path: str | Path) -> None:
    """Refuse before any work an output file :func:`atomic_write_bytes` would refuse at the
    end: an empty path, a folder, a device (``/dev/null``), a FIFO or a socket at ``path``, or
    a place where no file can be made (:func:`check_writable_place`).

    Raises
    ------
    WriteError
        Naming the path and the reason.
    """
    path = Path(path)
    _refuse_non_file(path)
    check_writable_place(path, str(path))


def check_output_folder(path: str | Path) -> None:
    """Refuse before any work a folder that files are to be written into: an empty path,
    something other than a folder at ``path`` (a file, ``/dev/null``), or a place where no
    file can be made (:func:`check_writable_place`).

    Raises
    ------
    WriteError
        Naming the path and the reason.
    """
    shown = str(path)
    if not shown.strip():
        raise WriteError(shown, "an empty path names no folder")
    path = Path(path)
    target = path.resolve() if path.is_symlink() else path
    if target.exists() and not target.is_dir():
        kind = "a file" if target.is_file() else "a device, FIFO or socket"
        raise WriteError(shown, f"it is {kind}, not a folder")
    check_writable_place(path, shown, inside=True)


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
