"""The campaign store: a measuring campaign that lives in a database (ISO/IEC 17025 7.5:
observations recorded when they are made, with who, with what and when; every change
traceable).

- :mod:`.schema`: the tables (SQLAlchemy Core); :mod:`.migrations`: Alembic builds them;
- :mod:`.database`: opening a store, SQLite (a file) or PostgreSQL (a URL), its schema checked;
- :mod:`.sqlite_file`: a SQLite file recognised without a write, a new one made whole;
- :mod:`.ledger`: campaigns, planned observations, observations and corrections, append-only;
- :mod:`.plans`: a plan file checked against the device;
- :mod:`.session`: the guided session's checks (number, range, gross error, repeat);
- :mod:`.lock`: one session per campaign at a time;
- :mod:`.export`: the measurement CSV of a stored campaign;
- :mod:`.records`: a campaign's whole record (who, with what, when, corrections), for a report;
"""

from __future__ import annotations

from .database import connect, engine_url, head_revision, is_store_file
from .export import export_csv
from .ledger import (
    CampaignInfo,
    Observation,
    PlannedObservation,
    campaign_info,
    correct,
    current_observations,
    list_campaigns,
    measurement_set,
    new_campaign,
    next_unmeasured,
    planned_observations,
    record,
)
from .lock import campaign_lock
from .plans import load_plan
from .records import CampaignRecord, campaign_record
from .session import MeasuringSession, Outcome, parse_reading

__all__ = ["CampaignInfo", "CampaignRecord", "MeasuringSession", "Observation", "Outcome",
           "PlannedObservation", "campaign_info", "campaign_lock", "campaign_record", "connect",
           "correct", "current_observations", "engine_url", "export_csv", "head_revision",
           "is_store_file", "list_campaigns", "load_plan", "measurement_set", "new_campaign",
           "next_unmeasured", "parse_reading", "planned_observations",
           "record"]
