"""quality flags of a result: converged, effective_period_complete, peak_found, step_refinements

Four nullable columns on ``simulations``, copied from ``sim.Metrics`` by the worker with the other metric
columns (``app.db.models.METRIC_COLUMNS``), three of them indexed for the list filters (``converged=false``).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15 17:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None

FLAGS = ("converged", "effective_period_complete", "peak_found")


def upgrade() -> None:
    with op.batch_alter_table("simulations") as batch:
        for name in FLAGS:
            batch.add_column(sa.Column(name, sa.Boolean(), nullable=True))
        batch.add_column(sa.Column("step_refinements", sa.Integer(), nullable=True))
    for name in FLAGS:
        op.create_index(f"ix_simulations_{name}", "simulations", [name])


def downgrade() -> None:
    for name in FLAGS:
        op.drop_index(f"ix_simulations_{name}", table_name="simulations")
    with op.batch_alter_table("simulations") as batch:
        for name in (*FLAGS, "step_refinements"):
            batch.drop_column(name)
