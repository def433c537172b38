"""Alembic's environment for the campaign store: always run on the connection kinverify
passes in ``config.attributes["connection"]`` (kinverify opens the store itself)."""

from __future__ import annotations

from alembic import context

from kinverify.campaign.store.schema import metadata

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=metadata,
                  render_as_batch=connection.dialect.name == "sqlite")
with context.begin_transaction():
    context.run_migrations()
