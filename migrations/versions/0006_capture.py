"""capture outcomes on simulations

Nine nullable columns on ``simulations``, copied from the capture metrics of a run with a target
(``sim.capture.outcome``; None without one): ``capture_outcome`` (captured, passed, bounced, undecided),
``captured``, ``captured_time``, ``first_contact_time``, ``area_at_first_contact``, ``contact_points_max``,
``peak_contact_force``, ``target_delta_v``, ``target_spin_final``; indexed where the list endpoint filters or
sorts on them.

Revision ID: 0006
Revises: 0002
Create Date: 2026-12-15 17:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None

COLUMNS = (
    ("capture_outcome", sa.String(length=16), True),
    ("captured", sa.Boolean(), True),
    ("captured_time", sa.Float(), False),
    ("first_contact_time", sa.Float(), True),
    ("area_at_first_contact", sa.Float(), True),
    ("contact_points_max", sa.Integer(), False),
    ("peak_contact_force", sa.Float(), True),
    ("target_delta_v", sa.Float(), True),
    ("target_spin_final", sa.Float(), False),
)


def upgrade() -> None:
    with op.batch_alter_table("simulations") as batch:
        for name, kind, _ in COLUMNS:
            batch.add_column(sa.Column(name, kind, nullable=True))
    for name, _, indexed in COLUMNS:
        if indexed:
            op.create_index(f"ix_simulations_{name}", "simulations", [name])


def downgrade() -> None:
    for name, _, indexed in reversed(COLUMNS):
        if indexed:
            op.drop_index(f"ix_simulations_{name}", table_name="simulations")
    with op.batch_alter_table("simulations") as batch:
        for name, _, _ in reversed(COLUMNS):
            batch.drop_column(name)
