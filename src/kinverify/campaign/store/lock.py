"""One measuring session per campaign at a time.

SQLite: an exclusive ``flock`` on a file beside the store (``STORE.campaign-ID.lock``,
removed when the session ends; a lock taken on a file removed meanwhile is taken again);
PostgreSQL: a session-level advisory lock. Both are the operating system's or the server's,
so a session killed outright (SIGKILL, a power cut) releases its campaign at once: no stale
lock to clear by hand.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Engine, func, select

from ...errors import CampaignBusyError

__all__ = ["campaign_lock"]

_PG_CLASS = 0x6B76          # "kv": the advisory locks' first key, the campaign id the second


@contextlib.contextmanager
def campaign_lock(engine: Engine, campaign_id: int) -> Iterator[None]:
    """Hold the campaign's session lock for the block.

    Raises
    ------
    CampaignBusyError
        Another session holds it.
    """
    busy = (f"campaign {campaign_id} is being measured by another session now: finish or end "
            "that one first (nothing is interleaved)")
    if engine.dialect.name == "sqlite":
        import fcntl

        path = Path(str(engine.url.database)).with_name(
            f"{Path(str(engine.url.database)).name}.campaign-{campaign_id}.lock")
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise CampaignBusyError(busy) from None
            try:   # the file may have been unlinked by a session ending meanwhile: retry
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            yield
        finally:
            path.unlink(missing_ok=True)   # while still held: no session can hold a stale one
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    with engine.connect() as conn:
        got = conn.execute(select(func.pg_try_advisory_lock(_PG_CLASS, campaign_id))).scalar()
        conn.commit()
        if not got:
            raise CampaignBusyError(busy)
        try:
            yield
        finally:
            conn.execute(select(func.pg_advisory_unlock(_PG_CLASS, campaign_id)))
            conn.commit()
