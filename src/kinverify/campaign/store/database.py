"""Opening a campaign store: SQLite by default (one file), PostgreSQL for a plant.

``--db FILE`` is a SQLite file (WAL journal, ``synchronous=FULL``, foreign keys on, a busy
timeout: a committed observation survives a power cut); ``--db postgresql://...`` a server
(the psycopg driver). The schema is built and upgraded by the Alembic migrations shipped in
:mod:`.migrations`; a store whose revision this kinverify does not know (a newer one wrote it)
is refused, never touched, and so is a file or database that is not a kinverify store. A SQLite
file is recognised read-only before anything writes into it, and a new one is made whole
(:mod:`.sqlite_file`); on PostgreSQL the schema is built under an advisory lock.
"""

from __future__ import annotations

import contextlib
import functools
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event, func, inspect, select
from sqlalchemy.engine import Connection, make_url
from sqlalchemy.exc import ArgumentError, DBAPIError, SQLAlchemyError

from ..._io import not_a_regular_file
from ..._locking import exclusive_lock
from ...errors import SchemaVersionError, StoreError
from .lock import PG_LOCK_CLASS, session_holder
from .sqlite_file import STORE_TABLES, new_store, recognise, schema_lock

__all__ = ["MIGRATIONS", "connect", "engine_url", "head_revision", "is_store_file",
           "known_revisions", "store_revision"]

MIGRATIONS = Path(__file__).with_name("migrations")
SQLITE_BUSY_TIMEOUT_MS = 10_000


def engine_url(db: str | Path) -> str:
    """The SQLAlchemy URL of ``--db``: a path is a SQLite file; ``postgresql://`` and
    ``postgres://`` take the psycopg driver."""
    text = str(db)
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", text):
        scheme = text.split("://", 1)[0]
        if scheme in ("postgresql", "postgres"):
            return "postgresql+psycopg://" + text.split("://", 1)[1]
        if scheme.startswith("sqlite"):
            name = make_url(text).database
            if not name or name == ":memory:" or "mode=memory" in text:
                raise StoreError(f"`db` {text}: an in-memory store keeps nothing; name a file")
            return text
        if scheme.startswith("postgresql+"):
            return text
        raise StoreError(f"`db` {text}: a SQLite file or a postgresql:// URL, not {scheme}://")
    if text == "":
        raise StoreError("`db` is empty: name a SQLite file or a postgresql:// URL")
    return f"sqlite:///{Path(text).resolve()}"


def _sqlite_path(db: str | Path) -> Path | None:
    url = engine_url(db)
    return Path(make_url(url).database or "") if url.startswith("sqlite") else None


def is_store_file(db: str | Path, other: str | Path) -> bool:
    """Whether ``other`` is the SQLite store ``db`` or one of its sidecar files."""
    path = _sqlite_path(db)
    if path is None:
        return False
    o = Path(other).resolve()
    same = path.resolve()
    if o == same or o.name.startswith(same.name + "-") or o.name.startswith(
            same.name + ".campaign-"):
        return o.parent == same.parent
    try:
        return o.exists() and same.exists() and o.samefile(same)
    except OSError:
        return False


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA journal_mode = WAL")
    cursor.execute("PRAGMA synchronous = FULL")
    cursor.execute("PRAGMA foreign_keys = ON")
    cursor.close()


def _alembic_config(connection: Connection) -> Any:
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def known_revisions() -> list[str]:
    """Every schema revision this kinverify knows, oldest first."""
    return list(_known_revisions())


@functools.cache
def _known_revisions() -> tuple[str, ...]:
    """The migrations shipped with this kinverify (read once: they do not change)."""
    from alembic.script import ScriptDirectory

    script = ScriptDirectory(str(MIGRATIONS))
    return tuple(s.revision for s in reversed(list(script.walk_revisions())))


def head_revision() -> str:
    """The newest schema revision this kinverify writes."""
    return known_revisions()[-1]


def store_revision(connection: Connection) -> str | None:
    """The store's schema revision (None for an empty database)."""
    from alembic.runtime.migration import MigrationContext

    return MigrationContext.configure(connection).get_current_revision()


def _describe(e: BaseException) -> str:
    orig = getattr(e, "orig", None)
    text = str(orig if orig is not None else e).strip().splitlines()
    return text[0] if text else type(e).__name__


@contextlib.contextmanager
def connect(db: str | Path, *, create: bool = False) -> Iterator[Engine]:
    """The store's engine, its schema checked (and built or upgraded when ``create``, or when
    the store is older than this kinverify).

    A SQLite file is recognised as a kinverify store, read-only, before anything writes into
    it (:func:`.sqlite_file.recognise`): an empty file, another application's database or a
    newer kinverify's store is refused, its bytes as they were. A new SQLite store
    (``create`` where no file is) is made whole: the block works on a temporary file beside
    it, renamed into place when the block ends without an exception, so the store appears
    with what the block stored (a ``campaign new``: its first campaign) or not at all; two at
    once are serialised by a lock (:func:`.sqlite_file.new_store`). On PostgreSQL, the schema
    is built or upgraded in one transaction under an advisory lock, so two at once build it
    once.

    Raises
    ------
    StoreError
        No store there (and not ``create``), not a store, not a database, cannot connect.
    SchemaVersionError
        A store written by a newer kinverify.
    """
    url = engine_url(db)
    if not url.startswith("sqlite"):
        with _open(url, db, create, _pg_schema_lock) as engine:
            yield engine
        return
    path = Path(make_url(url).database or "")
    _check_sqlite_path(path, db, create)
    if not (path.exists() or path.is_symlink()):
        with new_store(path, db) as tmp:
            if tmp is not None:
                with _open(f"sqlite:///{tmp}", db, True, _no_lock) as engine:
                    yield engine
                    with engine.connect() as conn:   # everything into the file itself
                        conn.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
                return
    _check_links(path, db)
    recognise(path, db, known_revisions(), SQLITE_BUSY_TIMEOUT_MS / 1000)
    with _open(url, db, create, lambda _conn: _sqlite_schema_lock(path, db)) as engine:
        yield engine


def _check_sqlite_path(path: Path, db: str | Path, create: bool) -> None:
    if not create and not (path.exists() or path.is_symlink()):
        raise StoreError(f"no campaign store at {db} (create one: a new `db`, kinverify "
                         "campaign new)")
    if create and not path.parent.is_dir():
        raise StoreError(f"cannot create the store {db}: no folder {path.parent}")
    problem = not_a_regular_file(path) if path.exists() else None
    if problem is not None:   # by stat alone, before anything opens it (a FIFO would block)
        raise StoreError(f"`db` {db}: {problem.strerror}; a store is a SQLite file")
    if path.is_symlink() and not path.exists():
        raise StoreError(f"`db` {db} is a link to nothing: a store is a SQLite file")


def _check_links(path: Path, db: str | Path) -> None:
    """Refuse a store with more than one name (a store being put in place by a hard link,
    where Linux has no RENAME_NOREPLACE, has two for a moment: its maker's lock is waited for)."""
    links = path.stat().st_nlink
    if links > 1:
        with _sqlite_schema_lock(path, db):
            links = path.stat().st_nlink
    if links > 1:
        raise StoreError(f"`db` {db} has {links} hard links: SQLite keeps its journal per "
                         "name, so sessions through two names would not see each other; open "
                         "it by one name (copy it, do not link it)")


@contextlib.contextmanager
def _sqlite_schema_lock(path: Path, db: str | Path) -> Iterator[None]:
    try:
        with exclusive_lock(schema_lock(path), StoreError(f"the store {db} is being made"),
                            holder=session_holder(), wait=True):
            yield
    except OSError as e:
        raise StoreError(f"cannot lock the store {db}: {e.strerror or e}") \
            from None


@contextlib.contextmanager
def _pg_schema_lock(conn: Connection) -> Iterator[None]:
    """Until the transaction ends: one schema build or upgrade at a time."""
    conn.execute(select(func.pg_advisory_xact_lock(PG_LOCK_CLASS, 0)))
    yield


@contextlib.contextmanager
def _no_lock(_conn: Connection) -> Iterator[None]:
    yield


SchemaLock = Callable[[Connection], contextlib.AbstractContextManager[None]]


@contextlib.contextmanager
def _open(url: str, db: str | Path, create: bool, serialise: SchemaLock) -> Iterator[Engine]:
    try:
        engine = create_engine(url, future=True)
    except (ArgumentError, ImportError, SQLAlchemyError) as e:
        raise StoreError(f"`db` {db}: {_describe(e)}") from None
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    try:
        with engine.begin() as conn:
            _check_schema(conn, db, create, serialise)
        yield engine
    except DBAPIError as e:
        raise StoreError(f"store {db}: {_describe(e)}") from None
    finally:
        engine.dispose()


def _schema_state(conn: Connection, db: str | Path) -> str | None:
    """The store's revision; None for a database with no tables."""
    tables = set(inspect(conn).get_table_names())
    if not tables:
        return None
    if not STORE_TABLES <= tables:
        shown = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
        raise StoreError(f"{db} is a database but not a kinverify campaign store (its tables: "
                         f"{shown}); it is left as it is")
    current = store_revision(conn)
    known = known_revisions()
    if current not in known:
        raise SchemaVersionError(f"{db} was written by a newer kinverify (schema revision "
                                 f"{current}; this one knows up to {known[-1]}): upgrade "
                                 "kinverify; the store is left untouched")
    return current


def _check_schema(conn: Connection, db: str | Path, create: bool,
                  serialise: SchemaLock) -> None:
    from alembic import command

    head = head_revision()
    current = _schema_state(conn, db)
    if current == head:
        return
    if current is None and not create:
        raise StoreError(f"{db} holds no campaign store yet (create one with kinverify "
                         "campaign new)")
    with serialise(conn):
        if _schema_state(conn, db) != head:   # another may have built it meanwhile
            command.upgrade(_alembic_config(conn), "head")
