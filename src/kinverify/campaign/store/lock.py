"""One measuring session per campaign at a time, whoever starts first, however close together.

SQLite: an exclusive ``flock`` on a file beside the store (``STORE.campaign-ID.lock``), placed
whole with its holder's description in it (:mod:`kinverify._locking`) and removed when the
session ends; PostgreSQL: a session-level advisory lock, its connection named after its holder
(``application_name``). Both are the operating system's or the server's, so a session killed
outright (SIGKILL, a power cut) releases its campaign at once: no stale lock to clear by hand.
A session refused names the campaign and the session that holds it.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Engine, func, select, text
from sqlalchemy.engine import Connection

from ..._locking import exclusive_lock
from ...errors import CampaignBusyError

__all__ = ["PG_LOCK_CLASS", "campaign_lock", "lock_path", "session_holder"]

#: "kv": the advisory locks' first key; the second is the campaign id (0: the schema's).
PG_LOCK_CLASS = 0x6B76
_PG_NAME_BYTES = 63        # the server keeps this much of an application_name


def _one_line(value: str, limit: int = 80) -> str:
    flat = " ".join(value.split())
    return flat if len(flat) <= limit else flat[:limit - 3] + "..."


def session_holder(operator: str | None = None) -> str:
    """Who a session is: its process, machine and operator (one line)."""
    who = f"pid {os.getpid()} on {_one_line(socket.gethostname(), 60)}"
    return (f"operator {_one_line(operator)}, " if operator and operator.strip() else "") + who


def lock_path(db: Path, campaign_id: int) -> Path:
    """The session lock file of a campaign of the SQLite store ``db``."""
    return db.with_name(f"{db.name}.campaign-{campaign_id}.lock")


def _busy(campaign_id: int, holder: str) -> CampaignBusyError:
    by = f" ({holder})" if holder else ""
    return CampaignBusyError(f"campaign {campaign_id} is being measured by another session "
                             f"now{by}: finish or end that one first (nothing is interleaved)")


def _utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


@contextlib.contextmanager
def campaign_lock(engine: Engine, campaign_id: int, *,
                  operator: str | None = None) -> Iterator[None]:
    """Hold the campaign's session lock for the block.

    Parameters
    ----------
    engine : Engine
        The open store.
    campaign_id : int
    operator : str or None
        Who measures: part of the holder's description another session is shown.

    Raises
    ------
    CampaignBusyError
        Another session holds it (the message names it).
    """
    holder = session_holder(operator)
    if engine.dialect.name == "sqlite":
        with exclusive_lock(lock_path(Path(str(engine.url.database)), campaign_id),
                            lambda found: _busy(campaign_id, found),
                            holder=f"{holder}, since {_utc_now()}"):
            yield
        return
    with engine.connect() as conn:
        name = ("kinverify " + holder).encode("utf-8")[:_PG_NAME_BYTES].decode("utf-8",
                                                                                "ignore")
        conn.execute(select(func.set_config("application_name", name, False)))
        got = conn.execute(select(func.pg_try_advisory_lock(PG_LOCK_CLASS,
                                                            campaign_id))).scalar()
        conn.commit()
        if not got:
            found = _pg_holder(conn, campaign_id)
            conn.execute(select(func.set_config("application_name", "", False)))
            conn.commit()
            raise _busy(campaign_id, found)
        try:
            yield
        finally:
            conn.execute(select(func.pg_advisory_unlock(PG_LOCK_CLASS, campaign_id)))
            conn.execute(select(func.set_config("application_name", "", False)))
            conn.commit()


def _pg_holder(conn: Connection, campaign_id: int) -> str:
    """The session holding a campaign's advisory lock, as the server describes it."""
    row = conn.execute(text(
        "SELECT l.pid, a.application_name, a.usename, a.state_change FROM pg_locks l "
        "LEFT JOIN pg_stat_activity a ON a.pid = l.pid "
        "WHERE l.locktype = 'advisory' AND l.granted AND l.objsubid = 2 "
        "AND l.classid::bigint = :c AND l.objid::bigint = :o "
        "AND l.database = (SELECT oid FROM pg_database WHERE datname = current_database())"),
        {"c": PG_LOCK_CLASS, "o": campaign_id}).first()
    if row is None:     # it ended between the two statements
        return ""
    pid, app, user, since = row
    who = (app.removeprefix("kinverify ") if app and app.startswith("kinverify ")
           else f"server process {pid}" + (f" of user {user}" if user else ""))
    when = (f", since {since.astimezone(_dt.UTC):%Y-%m-%d %H:%M:%S} UTC"
            if isinstance(since, _dt.datetime) else "")
    return f"{_one_line(who)}{when}"
