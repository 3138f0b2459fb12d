"""campaigns, and campaign membership on simulations

A ``campaigns`` table (one row per batch study) and four nullable columns on ``simulations``:
``campaign_id`` (foreign key, cascade on delete), ``campaign_member`` (index in the design's order),
``campaign_sweep`` (swept path of a one-at-a-time member) and ``campaign_inputs`` (JSON: the member's
varied inputs by dotted path), with a unique index on (campaign_id, campaign_member). See
app/db/models/campaigns.py.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-12 23:30:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "campaigns",
        sa.Column("id", sa.String(length=36), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("description", sa.Text(), nullable=True),
        sa.Column("kind", sa.String(length=32), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("spec", sa.JSON(), nullable=False),
        sa.Column("varied_paths", sa.JSON(), nullable=False),
        sa.Column("member_count", sa.Integer(), nullable=False),
        sa.Column("chunk_size", sa.Integer(), nullable=False),
        sa.Column("node_steps", sa.Float(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("cancelled_at", sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_campaigns")),
    )
    for column in ("name", "kind", "status", "created_at"):
        op.create_index(op.f(f"ix_campaigns_{column}"), "campaigns", [column])

    with op.batch_alter_table("simulations") as batch:
        batch.add_column(sa.Column("campaign_id", sa.String(length=36), nullable=True))
        batch.add_column(sa.Column("campaign_member", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("campaign_sweep", sa.String(length=255), nullable=True))
        batch.add_column(sa.Column("campaign_inputs", sa.JSON(), nullable=True))
        batch.create_foreign_key(
            op.f("fk_simulations_campaign_id_campaigns"), "campaigns", ["campaign_id"], ["id"], ondelete="CASCADE"
        )
        batch.create_index(
            op.f("ix_simulations_campaign_id_campaign_member"), ["campaign_id", "campaign_member"], unique=True
        )


def downgrade() -> None:
    with op.batch_alter_table("simulations") as batch:
        batch.drop_index(op.f("ix_simulations_campaign_id_campaign_member"))
        batch.drop_constraint(op.f("fk_simulations_campaign_id_campaigns"), type_="foreignkey")
        batch.drop_column("campaign_inputs")
        batch.drop_column("campaign_sweep")
        batch.drop_column("campaign_member")
        batch.drop_column("campaign_id")
    for column in ("name", "kind", "status", "created_at"):
        op.drop_index(op.f(f"ix_campaigns_{column}"), table_name="campaigns")
    op.drop_table("campaigns")
