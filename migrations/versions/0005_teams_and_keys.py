"""API keys, and the owning team of simulations and campaigns

An ``api_keys`` table (hashed tokens, each for a team; see app/db/models/keys.py) and a nullable, indexed
``team`` column on ``simulations`` and ``campaigns`` (NULL for work submitted to an open service, and for
every row stored before this revision).

Revision ID: 0005
Revises: 0002
Create Date: 2026-12-15 16:10:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "api_keys",
        sa.Column("id", sa.String(length=16), nullable=False),
        sa.Column("team", sa.String(length=100), nullable=False),
        sa.Column("admin", sa.Boolean(), nullable=False),
        sa.Column("key_hash", sa.String(length=64), nullable=False),
        sa.Column("prefix", sa.String(length=16), nullable=False),
        sa.Column("note", sa.String(length=200), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("revoked_at", sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_api_keys")),
        sa.UniqueConstraint("key_hash", name=op.f("uq_api_keys_key_hash")),
    )
    op.create_index(op.f("ix_api_keys_team"), "api_keys", ["team"])
    op.create_index(op.f("ix_api_keys_revoked_at"), "api_keys", ["revoked_at"])
    for table in ("simulations", "campaigns"):
        with op.batch_alter_table(table) as batch:
            batch.add_column(sa.Column("team", sa.String(length=100), nullable=True))
            batch.create_index(op.f(f"ix_{table}_team"), ["team"])


def downgrade() -> None:
    for table in ("campaigns", "simulations"):
        with op.batch_alter_table(table) as batch:
            batch.drop_index(op.f(f"ix_{table}_team"))
            batch.drop_column("team")
    op.drop_index(op.f("ix_api_keys_revoked_at"), table_name="api_keys")
    op.drop_index(op.f("ix_api_keys_team"), table_name="api_keys")
    op.drop_table("api_keys")
