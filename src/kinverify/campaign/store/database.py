"""Opening a campaign store: SQLite by default (one file), PostgreSQL for a plant.

``--db FILE`` is a SQLite file (WAL journal, ``synchronous=FULL``, foreign keys on, a busy
timeout: a committed observation survives a power cut); ``--db postgresql://...`` a server
(the psycopg driver). The schema is built and upgraded by the Alembic migrations shipped in
:mod:`.migrations`; a store whose revision this kinverify does not know (a newer one wrote it)
is refused, never touched.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event, inspect
from sqlalchemy.engine import Connection, make_url
from sqlalchemy.exc import ArgumentError, DBAPIError, SQLAlchemyError

from ..._io import not_a_regular_file
from ...errors import SchemaVersionError, StoreError

__all__ = ["MIGRATIONS", "connect", "engine_url", "head_revision", "is_store_file",
           "known_revisions", "new_sqlite_file", "store_revision"]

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
                raise StoreError(f"--db {text}: an in-memory store keeps nothing; name a file")
            return text
        if scheme.startswith("postgresql+"):
            return text
        raise StoreError(f"--db {text}: a SQLite file or a postgresql:// URL, not {scheme}://")
    if text == "":
        raise StoreError("--db is empty: name a SQLite file or a postgresql:// URL")
    return f"sqlite:///{Path(text).resolve()}"


def _sqlite_path(db: str | Path) -> Path | None:
    url = engine_url(db)
    return Path(make_url(url).database or "") if url.startswith("sqlite") else None


def new_sqlite_file(db: str | Path) -> Path | None:
    """The SQLite file a store at ``db`` would create (None: it exists, or is a server)."""
    path = _sqlite_path(db)
    return None if path is None or path.exists() else path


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
    from alembic.script import ScriptDirectory

    script = ScriptDirectory(str(MIGRATIONS))
    return [s.revision for s in reversed(list(script.walk_revisions()))]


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

    Raises
    ------
    StoreError
        No store there (and not ``create``), not a database, cannot connect.
    SchemaVersionError
        A store written by a newer kinverify.
    """
    url = engine_url(db)
    if url.startswith("sqlite"):
        path = Path(make_url(url).database or "")
        problem = not_a_regular_file(path) if path.exists() else None
        if problem is not None:   # before anything opens it (a FIFO would block)
            raise StoreError(f"--db {db}: {problem.strerror}; a store is a SQLite file")
        if not create and path.is_file() and path.stat().st_size == 0:
            raise StoreError(f"{db} is an empty file, not a campaign store (create one with "
                             "kinverify campaign new; an empty file is never written into)")
        if not create and not path.is_file():
            raise StoreError(f"no campaign store at {db} (create one with kinverify campaign "
                             "new --db FILE)")
        if create and not path.parent.is_dir():
            raise StoreError(f"cannot create the store {db}: no folder {path.parent}")
        if path.is_file() and path.stat().st_nlink > 1:
            raise StoreError(f"--db {db} has {path.stat().st_nlink} hard links: SQLite keeps its "
                             "journal per name, so sessions through two names would not see "
                             "each other; open it by one name (copy it, do not link it)")
    try:
        engine = create_engine(url, future=True)
    except (ArgumentError, ImportError, SQLAlchemyError) as e:
        raise StoreError(f"--db {db}: {_describe(e)}") from None
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    try:
        with engine.begin() as conn:
            _check_schema(conn, db, create)
        yield engine
    except DBAPIError as e:
        raise StoreError(f"store {db}: {_describe(e)}") from None
    finally:
        engine.dispose()


def _check_schema(conn: Connection, db: str | Path, create: bool) -> None:
    from alembic import command

    current = store_revision(conn)
    known = known_revisions()
    if current is None:
        tables = set(inspect(conn).get_table_names())
        if tables and "campaigns" not in tables:
            raise StoreError(f"{db} is a database but not a kinverify campaign store "
                             f"(its tables: {', '.join(sorted(tables)[:5])})")
        if not create:
            raise StoreError(f"{db} holds no campaign store yet (create one with kinverify "
                             "campaign new)")
    elif current not in known:
        raise SchemaVersionError(f"{db} was written by a newer kinverify (schema revision "
                                 f"{current}; this one knows up to {known[-1]}): upgrade "
                                 "kinverify; the store is left untouched")
    if current != known[-1]:
        command.upgrade(_alembic_config(conn), "head")
