"""The campaign store's first schema: device versions, instruments, operators, campaigns,
their planned observations and the observations, append-only.

Revision ID: 0001
Revises:
Create Date: 2026-12-14
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None

#: The tables whose rows are never updated or deleted once committed.
APPEND_ONLY = ("device_versions", "campaigns", "planned_observations", "observations")


def _when() -> sa.Column[str]:
    return sa.Column("created_at", sa.String(32), nullable=False)


def upgrade() -> None:
    op.create_table(
        "device_versions",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("kind", sa.String(40), nullable=False),
        sa.Column("sha256", sa.String(64), nullable=False),
        sa.Column("content", sa.Text, nullable=False),
        _when(),
        sa.UniqueConstraint("sha256", name="uq_device_versions_sha256"))
    op.create_table(
        "instruments",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("serial", sa.String(200), nullable=False, server_default=""),
        sa.Column("certificate", sa.Text, nullable=False, server_default=""),
        sa.Column("standard_uncertainty_mm", sa.Double, nullable=True),
        _when(),
        sa.UniqueConstraint("name", "serial", name="uq_instruments_name_serial"))
    op.create_table(
        "operators",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        _when(),
        sa.UniqueConstraint("name", name="uq_operators_name"))
    op.create_table(
        "campaigns",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("device_version_id", sa.Integer,
                  sa.ForeignKey("device_versions.id",
                                name="fk_campaigns_device_version_id_device_versions"),
                  nullable=False),
        sa.Column("design", sa.Text, nullable=False),
        sa.Column("plan_source", sa.Text, nullable=False),
        sa.Column("seed", sa.Integer, nullable=True),
        sa.Column("frame", sa.String(40), nullable=False),
        sa.Column("input_names", sa.Text, nullable=False),
        sa.Column("kinverify_version", sa.String(40), nullable=False),
        sa.Column("temperature_c", sa.Double, nullable=True),
        sa.Column("notes", sa.Text, nullable=False, server_default=""),
        _when())
    op.create_table(
        "planned_observations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("campaign_id", sa.Integer,
                  sa.ForeignKey("campaigns.id",
                                name="fk_planned_observations_campaign_id_campaigns"),
                  nullable=False),
        sa.Column("run_order", sa.Integer, nullable=False),
        sa.Column("point", sa.String(200), nullable=False),
        sa.Column("role", sa.String(20), nullable=False),
        sa.Column("replicate", sa.Integer, nullable=False),
        sa.Column("description", sa.Text, nullable=False, server_default=""),
        *(sa.Column(f"nominal_{a}", sa.Double, nullable=False) for a in "xyz"),
        sa.Column("input_1", sa.Double, nullable=False),
        sa.Column("input_2", sa.Double, nullable=False),
        sa.UniqueConstraint("campaign_id", "run_order", name="uq_planned_run_order"),
        sa.UniqueConstraint("campaign_id", "point", "replicate",
                            name="uq_planned_point_replicate"))
    op.create_table(
        "observations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("planned_id", sa.Integer,
                  sa.ForeignKey("planned_observations.id",
                                name="fk_observations_planned_id_planned_observations"),
                  nullable=False),
        *(sa.Column(f"measured_{a}", sa.Double, nullable=False) for a in "xyz"),
        sa.Column("measured_at", sa.String(32), nullable=False),
        sa.Column("operator_id", sa.Integer,
                  sa.ForeignKey("operators.id", name="fk_observations_operator_id_operators"),
                  nullable=True),
        sa.Column("instrument_id", sa.Integer,
                  sa.ForeignKey("instruments.id",
                                name="fk_observations_instrument_id_instruments"),
                  nullable=True),
        sa.Column("supersedes_id", sa.Integer,
                  sa.ForeignKey("observations.id",
                                name="fk_observations_supersedes_id_observations"),
                  nullable=True),
        sa.Column("reason", sa.Text, nullable=True),
        sa.Column("note", sa.Text, nullable=False, server_default=""),
        sa.UniqueConstraint("supersedes_id", name="uq_observations_supersedes_id"))
    op.create_index("uq_observations_first", "observations", ["planned_id"], unique=True,
                    sqlite_where=sa.text("supersedes_id IS NULL"),
                    postgresql_where=sa.text("supersedes_id IS NULL"))
    op.create_index("ix_planned_observations_campaign_id", "planned_observations",
                    ["campaign_id"])
    op.create_index("ix_observations_planned_id", "observations", ["planned_id"])
    _append_only()


def _append_only() -> None:
    """Triggers that refuse an UPDATE or a DELETE on the append-only tables."""
    dialect = op.get_bind().dialect.name
    if dialect == "sqlite":
        for table in APPEND_ONLY:
            for action in ("UPDATE", "DELETE"):
                op.execute(f"CREATE TRIGGER {table}_no_{action.lower()} BEFORE {action} ON "
                           f"{table} BEGIN SELECT RAISE(ABORT, '{table} is append-only'); END")
    elif dialect == "postgresql":
        op.execute("CREATE FUNCTION kinverify_append_only() RETURNS trigger AS $$ BEGIN "
                   "RAISE EXCEPTION '% is append-only', TG_TABLE_NAME; END $$ "
                   "LANGUAGE plpgsql")
        for table in APPEND_ONLY:
            op.execute(f"CREATE TRIGGER {table}_append_only BEFORE UPDATE OR DELETE ON "
                       f"{table} FOR EACH ROW EXECUTE FUNCTION kinverify_append_only()")


def downgrade() -> None:
    for table in ("observations", "planned_observations", "campaigns", "operators",
                  "instruments", "device_versions"):
        op.drop_table(table)
    if op.get_bind().dialect.name == "postgresql":
        op.execute("DROP FUNCTION kinverify_append_only()")
