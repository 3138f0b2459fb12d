"""the capture outcome's confirmation on simulations

One nullable, indexed column on ``simulations``: ``capture_outcome_confirmed``, copied from
``metrics.capture_outcome_confirmed`` (whether the runs of the accuracy guarantee compared with the result
reached its capture outcome; None without a target or without a run compared), so that the list endpoint can
select the confirmed captures (``captured=true&capture_outcome_confirmed=true``) in SQL.

Rows stored before the metric existed keep None: their stored metrics do not say it. Rows whose stored metrics
carry it (results stored by a worker of this revision's code before the upgrade) have it copied.

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-25 01:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None

COLUMN = "capture_outcome_confirmed"
BATCH = 1000
"""Rows read and updated at a time [-]."""


def upgrade() -> None:
    with op.batch_alter_table("simulations") as batch:
        batch.add_column(sa.Column(COLUMN, sa.Boolean(), nullable=True))
    op.create_index(f"ix_simulations_{COLUMN}", "simulations", [COLUMN])
    # Read in Python, not with a dialect's JSON operators: one statement for SQLite and PostgreSQL. Only the runs
    # with a target (capture_outcome set) are read, BATCH rows at a time in the order of their ids, so that a
    # database of a large campaign's results is not held in memory at once.
    simulations = sa.table("simulations", sa.column("id", sa.String), sa.column("metrics", sa.JSON),
                           sa.column("capture_outcome", sa.String), sa.column(COLUMN, sa.Boolean))
    connection = op.get_bind()
    update = (simulations.update().where(simulations.c.id == sa.bindparam("row_id"))
              .values({COLUMN: sa.bindparam("value")}))
    last = ""
    while True:
        rows = connection.execute(
            sa.select(simulations.c.id, simulations.c.metrics)
            .where(simulations.c.capture_outcome.is_not(None), simulations.c.id > last)
            .order_by(simulations.c.id).limit(BATCH)
        ).all()
        if not rows:
            return
        confirmed = [{"row_id": row_id, "value": metrics[COLUMN]} for row_id, metrics in rows
                     if isinstance(metrics, dict) and isinstance(metrics.get(COLUMN), bool)]
        if confirmed:
            connection.execute(update, confirmed)
        last = rows[-1][0]


def downgrade() -> None:
    op.drop_index(f"ix_simulations_{COLUMN}", table_name="simulations")
    with op.batch_alter_table("simulations") as batch:
        batch.drop_column(COLUMN)
