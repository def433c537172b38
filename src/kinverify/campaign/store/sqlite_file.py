"""The SQLite file of a store: recognised without writing a byte, and made whole.

- :func:`recognise` reads a file, read-only, before anything writes into it: SQLite's header,
  then its tables and schema revision (through a read-only connection, or an ``immutable``
  one for a WAL file with no ``-wal`` beside it, which a read-only connection would make). A
  file that is empty, not SQLite, another application's database, or a store of a newer
  kinverify is refused with its bytes as they were and nothing left beside it.
- :func:`new_store` makes a store where no file is: under a lock beside it
  (``STORE.campaign-schema.lock``, waited for), in a temporary file beside it
  (``STORE.campaign-new-PID``) that the caller fills, then renamed into place only if no file
  has appeared there (``renameat2(RENAME_NOREPLACE)``, else a hard link). Two ``campaign
  new`` at once: one makes the store (with its first campaign), the other waits and then adds
  its campaign to it. A store is never seen half-made, and a run removes only its own
  temporary files (a killed run's are removed by the next one that holds the lock).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import os
import sqlite3
from collections.abc import Iterator
from pathlib import Path

from ..._locking import exclusive_lock
from ...errors import SchemaVersionError, StoreError
from .lock import session_holder

__all__ = ["STORE_TABLES", "new_store", "recognise", "schema_lock"]

#: The tables every kinverify store has (its revision in ``alembic_version``).
STORE_TABLES = frozenset({"alembic_version", "device_versions", "campaigns",
                          "planned_observations", "observations"})
_HEADER = b"SQLite format 3\x00"
_SIDECARS = ("-wal", "-shm", "-journal")


def schema_lock(path: Path) -> Path:
    """The lock file that serialises making (and upgrading) the store at ``path``."""
    return path.with_name(f"{path.name}.campaign-schema.lock")


def _stamp(path: Path) -> tuple[int, int, int, bool]:
    st = path.stat()
    return st.st_ino, st.st_size, st.st_mtime_ns, Path(f"{path}-wal").exists()


def _read_schema(path: Path, immutable: bool,
                 timeout_s: float) -> tuple[list[str], list[str]]:
    """The file's table names and the rows of its ``alembic_version`` (read-only)."""
    uri = path.as_uri() + ("?immutable=1" if immutable else "?mode=ro")
    con = sqlite3.connect(uri, uri=True, timeout=timeout_s)
    try:
        tables = sorted(r[0] for r in con.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'"))
        versions = ([str(r[0]) for r in con.execute("SELECT version_num FROM alembic_version")]
                    if STORE_TABLES <= set(tables) else [])
        return tables, versions
    finally:
        con.close()


def recognise(path: Path, db: str | Path, known: list[str], timeout_s: float) -> str:
    """The schema revision of the kinverify store at ``path``; writes nothing.

    Raises
    ------
    StoreError
        An empty file, not a SQLite database, a database that is not a kinverify store.
    SchemaVersionError
        A store of a newer kinverify.
    """
    try:
        with path.open("rb") as fh:
            head = fh.read(100)
    except OSError as e:
        raise StoreError(f"cannot read the store {db}: {e.strerror or e}") from None
    if not head:
        raise StoreError(f"{db} is an empty file, not a campaign store: kinverify makes a "
                         "store only where no file is (a new `db`) and never "
                         "writes into a file it did not make; remove the empty file, or name "
                         "another")
    if len(head) < 100 or not head.startswith(_HEADER):
        raise StoreError(f"{db} is not a database (not a SQLite file), so not a campaign "
                         "store; it is left as it is")
    wal = head[18] == 2
    tables: list[str] = []
    versions: list[str] = []
    try:
        for _ in range(5):   # a writer may change the file while it is read: read it again
            before = _stamp(path)
            failed: sqlite3.Error | None = None
            try:
                tables, versions = _read_schema(path, wal and not before[3], timeout_s)
            except sqlite3.Error as e:
                failed = e
            if _stamp(path) == before:
                break
    except OSError as e:
        raise StoreError(f"cannot read the store {db}: {e.strerror or e}") from None
    if failed is not None:
        first = (str(failed).strip().splitlines() or [type(failed).__name__])[0]
        raise StoreError(f"store {db}: {first}; it is left as it is")
    if not STORE_TABLES <= set(tables):
        what = (f"its tables: {', '.join(tables[:5])}" + (", ..." if len(tables) > 5 else "")
                if tables else "it has no tables")
        raise StoreError(f"{db} is a SQLite database but not a kinverify campaign store "
                         f"({what}); it is left as it is")
    if len(versions) != 1:
        raise StoreError(f"{db} has {len(versions)} schema revisions recorded, not one: not a "
                         "store kinverify wrote; it is left as it is")
    if versions[0] not in known:
        raise SchemaVersionError(f"{db} was written by a newer kinverify (schema revision "
                                 f"{versions[0]}; this one knows up to {known[-1]}): upgrade "
                                 "kinverify; the store is left untouched")
    return versions[0]


def _rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst`` unless ``dst`` exists (FileExistsError): one
    ``renameat2(RENAME_NOREPLACE)`` where Linux offers it, else a hard link and an unlink."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        renameat2 = None
    if renameat2 is not None:
        at_fdcwd, rename_noreplace = -100, 1
        if renameat2(at_fdcwd, os.fsencode(src), at_fdcwd, os.fsencode(dst),
                     rename_noreplace) == 0:
            return
        code = ctypes.get_errno()
        if code == errno.EEXIST:
            raise FileExistsError(code, os.strerror(code), str(dst))
        if code not in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
            raise OSError(code, os.strerror(code), str(dst))
    os.link(src, dst)
    os.unlink(src)


def _remove(path: Path) -> None:
    for suffix in ("", *_SIDECARS):
        Path(f"{path}{suffix}").unlink(missing_ok=True)


def _settled(tmp: Path, db: str | Path) -> None:
    """The new store in one file: its WAL checkpointed into it (an empty one removed)."""
    wal = Path(f"{tmp}-wal")
    if wal.exists() and wal.stat().st_size > 0:
        raise StoreError(f"the new store {db} did not close cleanly (its journal is not "
                         "empty): nothing was made")
    for suffix in _SIDECARS:
        Path(f"{tmp}{suffix}").unlink(missing_ok=True)


@contextlib.contextmanager
def new_store(path: Path, db: str | Path) -> Iterator[Path | None]:
    """A temporary file to make the store at ``path`` in, renamed into place when the block
    ends without an exception (removed otherwise); None when a file is at ``path`` by the
    time the lock is held (open that one instead).

    Raises
    ------
    StoreError
        The folder cannot be written, or a file appeared at ``path`` while the block ran
        (the block's work is not kept; that file is not touched).
    """
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(exclusive_lock(
                schema_lock(path), StoreError(f"the store {db} is being made"),
                holder=session_holder(), wait=True))
        except OSError as e:
            raise StoreError(f"cannot create the store {db}: {e.strerror or e}") from None
        if path.exists() or path.is_symlink():
            yield None
            return
        for stale in path.parent.glob(f"{glob.escape(path.name)}.campaign-new-*"):
            _remove(stale)          # a killed run's: its maker held this lock, so is gone
        tmp = path.with_name(f"{path.name}.campaign-new-{os.getpid()}")
        try:
            yield tmp
            _settled(tmp, db)
            _put_in_place(tmp, path, db)
        finally:
            _remove(tmp)


def _put_in_place(tmp: Path, path: Path, db: str | Path) -> None:
    try:
        _rename_noreplace(tmp, path)
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except FileExistsError:
        raise StoreError(f"a file appeared at {db} while the store was being made: it is left "
                         "as it is, and nothing was stored") from None
    except OSError as e:
        raise StoreError(f"cannot create the store {db}: {e.strerror or e}") from None
