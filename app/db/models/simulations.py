"""``simulations``: one row per submitted scenario. The scenario is stored whole (``scenario``, JSON) and the
inputs people filter on are copied to indexed columns; once the run succeeds, the metrics are stored whole
(``metrics``, JSON, the names of ``tethernet run --json``) and as indexed scalar columns. Units are SI.

``simulation_outputs``: one row per succeeded simulation with its time series and snapshots, each a
compressed numpy archive (see :mod:`app.db.arrays`), served by the API as JSON or CSV.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.db.base import Base
from app.db.models.columns import UTCDateTime, new_id, utcnow
from app.db.statuses import SimulationStatus


class Simulation(Base):
    __tablename__ = "simulations"

    id: Mapped[str] = mapped_column(String(36), primary_key=True, default=new_id)
    status: Mapped[str] = mapped_column(String(16), index=True, default=SimulationStatus.queued.value)
    progress: Mapped[float] = mapped_column(Float, default=0.0, doc="Fraction of numerics.t_end simulated [-]")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), index=True, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    lease_expires_at: Mapped[datetime | None] = mapped_column(
        UTCDateTime(), index=True, doc="A running row past this instant has lost its worker"
    )
    attempts: Mapped[int] = mapped_column(Integer, default=0, doc="Times a worker started this job [-]")
    sent_at: Mapped[datetime | None] = mapped_column(
        UTCDateTime(), doc="When the job's latest message was sent to the broker (the outbox's record)"
    )
    send_count: Mapped[int] = mapped_column(Integer, default=0, doc="Messages sent for this job so far [-]")
    worker: Mapped[str | None] = mapped_column(String(255), doc="node@host:pid of the worker running it")
    error: Mapped[str | None] = mapped_column(Text, doc="Why the run failed or was cancelled")
    error_field: Mapped[str | None] = mapped_column(String(255), doc="Input to change, dotted path")

    scenario: Mapped[dict[str, Any]] = mapped_column(JSON)
    engine: Mapped[str] = mapped_column(String(32), index=True)
    material: Mapped[str] = mapped_column(String(64), index=True)
    knots_per_side: Mapped[int] = mapped_column(Integer, index=True)
    mesh_length: Mapped[float] = mapped_column(Float, doc="[m]")
    net_side: Mapped[float] = mapped_column(Float, index=True, doc="(N - 1) l0 [m]")
    cable_diameter: Mapped[float] = mapped_column(Float, doc="[m]")
    bullet_mass: Mapped[float] = mapped_column(Float, index=True, doc="[kg]")
    speed: Mapped[float] = mapped_column(Float, index=True, doc="Shooting speed [m/s]")
    shooting_angle: Mapped[float] = mapped_column(Float, index=True, doc="[deg]")
    t_end: Mapped[float] = mapped_column(Float, doc="[s]")
    node_steps: Mapped[float] = mapped_column(Float, doc="Work estimate [-]")

    metrics: Mapped[dict[str, Any] | None] = mapped_column(JSON, doc="Metrics, names as in the CLI JSON")
    max_area: Mapped[float | None] = mapped_column(Float, index=True, doc="[m^2]")
    deployment_time: Mapped[float | None] = mapped_column(Float, index=True, doc="[s]")
    travelling_distance: Mapped[float | None] = mapped_column(Float, index=True, doc="[m]")
    effective_period: Mapped[float | None] = mapped_column(Float, index=True, doc="[s]")
    peak_tension: Mapped[float | None] = mapped_column(Float, index=True, doc="[N]")
    peak_strain: Mapped[float | None] = mapped_column(Float, index=True, doc="[-]")
    cable_broken: Mapped[bool | None] = mapped_column(Boolean, index=True)
    energy_balance_error: Mapped[float | None] = mapped_column(Float, index=True, doc="[-]")
    com_speed: Mapped[float | None] = mapped_column(Float, index=True, doc="[m/s]")
    capture_time: Mapped[float | None] = mapped_column(Float, index=True, doc="[s]")
    capture_in_window: Mapped[bool | None] = mapped_column(Boolean, index=True)
    # The capture outcome of a run with a target (sim.capture); None without one. Migration 0006.
    capture_outcome: Mapped[str | None] = mapped_column(
        String(16), index=True, doc="captured, passed, bounced or undecided"
    )
    captured: Mapped[bool | None] = mapped_column(Boolean, index=True)
    captured_time: Mapped[float | None] = mapped_column(Float, doc="Start of the capture hold [s]")
    first_contact_time: Mapped[float | None] = mapped_column(Float, index=True, doc="[s]")
    area_at_first_contact: Mapped[float | None] = mapped_column(Float, index=True, doc="[m^2]")
    contact_points_max: Mapped[int | None] = mapped_column(Integer, doc="[-]")
    peak_contact_force: Mapped[float | None] = mapped_column(Float, index=True, doc="[N]")
    target_delta_v: Mapped[float | None] = mapped_column(Float, index=True, doc="[m/s]")
    target_spin_final: Mapped[float | None] = mapped_column(Float, doc="[rad/s]")
    capture_outcome_confirmed: Mapped[bool | None] = mapped_column(
        Boolean, index=True, doc="The runs compared with the result reached its capture outcome (migration 0007)"
    )
    net_mass: Mapped[float | None] = mapped_column(Float, doc="[kg]")
    simulated_time: Mapped[float | None] = mapped_column(Float, doc="[s]")
    converged: Mapped[bool | None] = mapped_column(Boolean, index=True, doc="The accuracy guarantee held")
    effective_period_complete: Mapped[bool | None] = mapped_column(
        Boolean, index=True, doc="The effective window closed before the run ended"
    )
    peak_found: Mapped[bool | None] = mapped_column(Boolean, index=True, doc="The area peaked within the run")
    step_refinements: Mapped[int | None] = mapped_column(Integer, doc="Halvings of the automatic step [-]")
    wall_time: Mapped[float | None] = mapped_column(Float, doc="Wall time of the run and its accuracy runs [s]")
    steps: Mapped[int | None] = mapped_column(Integer, doc="Integration steps [-]")
    time_step: Mapped[float | None] = mapped_column(Float, doc="Integration step used [s]")

    team: Mapped[str | None] = mapped_column(
        String(100), index=True, doc="Team of the API key that submitted it (NULL: submitted to an open service)"
    )

    # Campaign membership (app.db.models.campaigns); all None for a simulation submitted on its own.
    campaign_id: Mapped[str | None] = mapped_column(
        String(36), ForeignKey("campaigns.id", ondelete="CASCADE"), doc="The campaign this run is a member of"
    )
    campaign_member: Mapped[int | None] = mapped_column(Integer, doc="Index of the member in the design's order")
    campaign_sweep: Mapped[str | None] = mapped_column(String(255), doc="Swept path (one-at-a-time designs)")
    campaign_inputs: Mapped[dict[str, Any] | None] = mapped_column(
        JSON, doc="The member's value of every varied input, by dotted path (materials by name)"
    )

    outputs: Mapped[SimulationOutput | None] = relationship(
        back_populates="simulation", cascade="all, delete-orphan", passive_deletes=True, lazy="raise"
    )


METRIC_COLUMNS = (
    "max_area",
    "deployment_time",
    "travelling_distance",
    "effective_period",
    "peak_tension",
    "peak_strain",
    "cable_broken",
    "energy_balance_error",
    "com_speed",
    "capture_time",
    "capture_in_window",
    "net_mass",
    "simulated_time",
    "converged",
    "effective_period_complete",
    "peak_found",
    "step_refinements",
    "capture_outcome",
    "captured",
    "captured_time",
    "first_contact_time",
    "area_at_first_contact",
    "contact_points_max",
    "peak_contact_force",
    "target_delta_v",
    "target_spin_final",
    "capture_outcome_confirmed",
)
"""Scalar metrics copied from ``sim.Metrics`` to columns of the same name."""


class SimulationOutput(Base):
    __tablename__ = "simulation_outputs"

    simulation_id: Mapped[str] = mapped_column(
        String(36), ForeignKey("simulations.id", ondelete="CASCADE"), primary_key=True
    )
    encoding: Mapped[str] = mapped_column(String(32), default="npz-deflate", doc="See app.db.arrays")
    sample_count: Mapped[int] = mapped_column(Integer, doc="Time-series rows [-]")
    snapshot_count: Mapped[int] = mapped_column(Integer, doc="Snapshots [-]")
    timeseries: Mapped[bytes] = mapped_column(LargeBinary, doc="Compressed archive of the flat columns")
    snapshots: Mapped[bytes] = mapped_column(LargeBinary, doc="Compressed archive: time, points, polylines")

    simulation: Mapped[Simulation] = relationship(back_populates="outputs")

