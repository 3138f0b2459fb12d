"""simulations and their outputs: the first schema

See app/db/models/simulations.py for what each column means (SI units).

Revision ID: 0001
Revises:
Create Date: 2026-12-12 23:03:14.180553
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None

INDEXED = (
    "bullet_mass",
    "cable_broken",
    "capture_in_window",
    "capture_time",
    "com_speed",
    "created_at",
    "deployment_time",
    "effective_period",
    "energy_balance_error",
    "engine",
    "knots_per_side",
    "lease_expires_at",
    "material",
    "max_area",
    "net_side",
    "peak_strain",
    "peak_tension",
    "shooting_angle",
    "speed",
    "status",
    "travelling_distance",
)


def upgrade() -> None:
    op.create_table(
        "simulations",
        sa.Column("id", sa.String(length=36), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("progress", sa.Float(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("heartbeat_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("lease_expires_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("worker", sa.String(length=255), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("error_field", sa.String(length=255), nullable=True),
        sa.Column("scenario", sa.JSON(), nullable=False),
        sa.Column("engine", sa.String(length=32), nullable=False),
        sa.Column("material", sa.String(length=64), nullable=False),
        sa.Column("knots_per_side", sa.Integer(), nullable=False),
        sa.Column("mesh_length", sa.Float(), nullable=False),
        sa.Column("net_side", sa.Float(), nullable=False),
        sa.Column("cable_diameter", sa.Float(), nullable=False),
        sa.Column("bullet_mass", sa.Float(), nullable=False),
        sa.Column("speed", sa.Float(), nullable=False),
        sa.Column("shooting_angle", sa.Float(), nullable=False),
        sa.Column("t_end", sa.Float(), nullable=False),
        sa.Column("node_steps", sa.Float(), nullable=False),
        sa.Column("metrics", sa.JSON(), nullable=True),
        sa.Column("max_area", sa.Float(), nullable=True),
        sa.Column("deployment_time", sa.Float(), nullable=True),
        sa.Column("travelling_distance", sa.Float(), nullable=True),
        sa.Column("effective_period", sa.Float(), nullable=True),
        sa.Column("peak_tension", sa.Float(), nullable=True),
        sa.Column("peak_strain", sa.Float(), nullable=True),
        sa.Column("cable_broken", sa.Boolean(), nullable=True),
        sa.Column("energy_balance_error", sa.Float(), nullable=True),
        sa.Column("com_speed", sa.Float(), nullable=True),
        sa.Column("capture_time", sa.Float(), nullable=True),
        sa.Column("capture_in_window", sa.Boolean(), nullable=True),
        sa.Column("net_mass", sa.Float(), nullable=True),
        sa.Column("simulated_time", sa.Float(), nullable=True),
        sa.Column("wall_time", sa.Float(), nullable=True),
        sa.Column("steps", sa.Integer(), nullable=True),
        sa.Column("time_step", sa.Float(), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_simulations")),
    )
    for column in INDEXED:
        op.create_index(op.f(f"ix_simulations_{column}"), "simulations", [column])

    op.create_table(
        "simulation_outputs",
        sa.Column("simulation_id", sa.String(length=36), nullable=False),
        sa.Column("encoding", sa.String(length=32), nullable=False),
        sa.Column("sample_count", sa.Integer(), nullable=False),
        sa.Column("snapshot_count", sa.Integer(), nullable=False),
        sa.Column("timeseries", sa.LargeBinary(), nullable=False),
        sa.Column("snapshots", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(
            ["simulation_id"],
            ["simulations.id"],
            name=op.f("fk_simulation_outputs_simulation_id_simulations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("simulation_id", name=op.f("pk_simulation_outputs")),
    )


def downgrade() -> None:
    op.drop_table("simulation_outputs")
    for column in INDEXED:
        op.drop_index(op.f(f"ix_simulations_{column}"), table_name="simulations")

    op.drop_table("simulations")
