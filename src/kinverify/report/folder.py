"""A report folder is all one run or untouched.

:func:`report_folder` gives a run a fresh temporary folder *beside* ``--out``, and swaps it in
for the old report only when the run has written everything: the two folders are exchanged in
one ``renameat2(RENAME_EXCHANGE)`` where Linux offers it, else by two renames whose half-way
state (the old report put aside, no ``--out``) the next run repairs before anything else.
Whatever stops a run (an error, Ctrl-C, SIGKILL, a power cut), ``--out`` holds either the
complete old report or the complete new one, a figure the new run did not draw is never left
from an old one, and no temporary file is ever inside ``--out``.

Two runs into one ``--out`` at once: the second is refused (:class:`ReportBusyError`), by a
``flock`` beside the folder that the operating system releases when its holder dies.

A folder that holds anything a report does not (``report.html``, ``results.json``,
``report.pdf``, ``observations.csv``, ``figures/*.png|svg``) is refused rather than replaced:
a report is never written over a user's other files.

:func:`check_report_folder` says all of that (but a run writing it now) before any work: the
command line calls it as it parses ``--out-dir``, and :func:`kinverify.jobs.verify_campaign`
first thing.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .._io import check_writable_place, current_umask, os_error_reason
from .._locking import exclusive_lock
from ..errors import ReportBusyError, WriteError

__all__ = ["REPORT_FILES", "check_report_folder", "report_folder"]

REPORT_FILES = frozenset({"report.html", "results.json", "report.pdf", "observations.csv",
                          "figures"})
_FIGURE_SUFFIXES = (".png", ".svg")


def _tag(out: Path) -> str:
    return f".{out.name}.kinverify"


def _foreign_entry(out: Path) -> str | None:
    """The first entry of ``out`` that a report does not have, if any."""
    for entry in sorted(os.listdir(out)):
        if entry not in REPORT_FILES:
            return entry
    figures = out / "figures"
    if figures.is_dir() and not figures.is_symlink():
        for entry in sorted(os.listdir(figures)):
            if not entry.endswith(_FIGURE_SUFFIXES) or not (figures / entry).is_file():
                return f"figures/{entry}"
    elif figures.exists() or figures.is_symlink():
        return "figures"
    return None


def _check_target(out: Path, shown: str) -> None:
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        kind = ("a symbolic link" if out.is_symlink() else "a file" if out.is_file() else
                "a device, FIFO or socket")
        raise WriteError(shown, f"it is {kind}, not a report folder")
    if out.is_dir() and not os.access(out, os.W_OK):
        raise WriteError(shown, "Permission denied: the folder is read-only (its protection "
                                "is kept: a report does not replace it)")
    if out.is_dir():
        foreign = _foreign_entry(out)
        if foreign is not None:
            raise WriteError(shown, f"it holds {foreign!r}, which no kinverify report has: "
                                       "give a new or empty folder (a report replaces its "
                                       "whole folder)")


def _placed(out: str | Path) -> Path:
    """``out``, absolute, refused where no report folder can be: an empty path, the file
    system's root, the working folder or one that holds it."""
    shown = str(out)
    if not shown.strip():
        raise WriteError(shown, "an empty path names no folder")
    path = Path(os.path.abspath(out))
    if path == path.parent:
        raise WriteError(shown, "a report cannot replace the file system's root")
    if path == Path.cwd() or path in Path.cwd().parents:
        raise WriteError(shown, "it is the working folder (or holds it): give a folder for the "
                                "report inside it")
    return path


def check_report_folder(out: str | Path) -> None:
    """Refuse, before any work and making nothing, a report folder :func:`report_folder`
    would refuse at the end of the run: an empty path, the root, the working folder, a file,
    a device or a link at ``out``, a read-only folder, one holding files no report has, or a
    place where the run cannot write beside it (a parent that is a file, ``/proc``).

    Raises
    ------
    WriteError
        Naming ``out`` and the reason.
    """
    shown = str(out)
    path = _placed(out)
    check_writable_place(Path(out), shown)   # beside it: where the new folder and lock go
    try:
        _check_target(path, shown)
    except WriteError:
        raise
    except OSError as e:   # a folder that cannot be listed
        raise WriteError(shown, os_error_reason(e, path)) from None


def _repair(out: Path) -> None:
    """Undo what dead runs left beside ``out``: restore an old report put aside with no new
    one swapped in, and remove unfinished folders."""
    tag = _tag(out)
    for entry in sorted(out.parent.glob(f"{tag}-old-*")):
        if not out.exists():
            os.replace(entry, out)
        else:
            shutil.rmtree(entry, ignore_errors=True)
    for entry in out.parent.glob(f"{tag}-new-*"):
        shutil.rmtree(entry, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux renameat2 RENAME_EXCHANGE); False if unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _swap_in(new: Path, out: Path) -> None:
    if not out.exists():
        os.replace(new, out)
    elif _exchange(new, out):
        shutil.rmtree(new)      # now the old report
    else:
        old = Path(tempfile.mkdtemp(prefix=f"{_tag(out)}-old-", dir=out.parent))
        os.replace(out, old)    # a run killed here: the next run's _repair restores it
        os.replace(new, out)
        shutil.rmtree(old)
    fd = os.open(out.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def report_folder(out: str | Path) -> Iterator[Path]:
    """A fresh folder to write a report into; swapped in for ``out`` when the block ends
    without an exception, removed otherwise.

    Raises
    ------
    ReportBusyError
        Another run is writing ``out`` now.
    WriteError
        ``out`` is a file or a link, holds files no report has, or its parent cannot be
        written.
    """
    shown = str(out)
    out = _placed(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise WriteError(shown, os_error_reason(e, out)) from None
    busy = ReportBusyError(f"another kinverify run is writing {shown} now: wait for it to "
                           "end, or give another `out`")
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(exclusive_lock(out.parent / f"{_tag(out)}-lock", busy))
            _repair(out)
            _check_target(out, shown)
            new = Path(tempfile.mkdtemp(prefix=f"{_tag(out)}-new-", dir=out.parent))
            os.chmod(new, 0o777 & ~current_umask())
        except WriteError:
            raise
        except OSError as e:
            raise WriteError(shown, os_error_reason(e, out)) from None
        try:
            yield new
            _swap_in(new, out)
        except BaseException as e:
            shutil.rmtree(new, ignore_errors=True)
            if isinstance(e, OSError) and not isinstance(e, WriteError):
                raise WriteError(shown, os_error_reason(e, out)) from None
            raise
