"""One measuring session per campaign at a time.

SQLite: an exclusive ``flock`` on a file beside the store (``STORE.campaign-ID.lock``,
removed when the session ends; a lock taken on a file removed meanwhile is taken again);
PostgreSQL: a session-level advisory lock. Both are the operating system's or the server's,
so a session killed outright (SIGKILL, a power cut) releases its campaign at once: no stale
lock to clear by hand.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Engine, func, select

from ..._locking import exclusive_lock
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
        db = Path(str(engine.url.database))
        with exclusive_lock(db.with_name(f"{db.name}.campaign-{campaign_id}.lock"),
                            CampaignBusyError(busy)):
            yield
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
