"""``python tests/at_once.py READY GO ARGS...``: ``kinverify ARGS`` in a process that first
imports what the command needs, then writes one byte to the file descriptor READY and waits
until GO is closed (an end of file: every waiting process is released at the same moment).
The test starting several of them knows, without a clock, that all are at the starting line
when it has read one byte from each; then it closes GO."""

from __future__ import annotations

import os
import sys

import alembic.command
import alembic.runtime.migration
import sqlalchemy.dialects.sqlite

import kinverify.campaign.design
import kinverify.campaign.store
import kinverify.cli.campaign
import kinverify.cli.campaign_session
from kinverify.cli import main

LOADED = (alembic.command, alembic.runtime.migration, sqlalchemy.dialects.sqlite,
          kinverify.campaign.design, kinverify.campaign.store, kinverify.cli.campaign,
          kinverify.cli.campaign_session)

if __name__ == "__main__":
    ready, go = int(sys.argv[1]), int(sys.argv[2])
    os.write(ready, b"r")
    os.close(ready)
    while os.read(go, 1):
        pass
    os.close(go)
    sys.exit(main(sys.argv[3:]))
