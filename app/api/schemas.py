"""Request and response bodies of the API. This module imports only pydantic (the ORM rows are duck-typed),
so that the Python client (:mod:`tethernet_client`) shares these models without the server's packages."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, Field

if TYPE_CHECKING:
    from app.db.models import Simulation

StatusName = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class Inputs(BaseModel):
    """The scenario's filterable inputs (copied to indexed columns)."""

    engine: str
    material: str
    knots_per_side: int = Field(..., description="N [-]")
    net_side: float = Field(..., description="(N - 1) l0 [m]")
    mesh_length: float = Field(..., description="l0 [m]")
    cable_diameter: float = Field(..., description="d [m]")
    bullet_mass: float = Field(..., description="m_b [kg]")
    speed: float = Field(..., description="Shooting speed [m/s]")
    shooting_angle: float = Field(..., description="[deg]")
    t_end: float = Field(..., description="Simulated time bound [s]")


class ErrorInfo(BaseModel):
    message: str
    field: str | None = Field(None, description="Dotted path of the input to change, if one is to blame")


class Stats(BaseModel):
    wall_time: float | None = Field(None, description="Integration wall time [s]")
    steps: int | None = None
    time_step: float | None = Field(None, description="Integration step used [s]")
    attempts: int = Field(..., description="Times a worker started this job")


class SimulationSummary(BaseModel):
    id: str
    status: StatusName
    progress: float = Field(..., description="Fraction of numerics.t_end simulated [-]")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    inputs: Inputs
    metrics: dict[str, Any] | None = Field(
        None, description="The run's metrics (names as in `tethernet run --json`), once succeeded"
    )
    error: ErrorInfo | None = None
    campaign_id: str | None = Field(None, description="The campaign this run is a member of, if any")
    campaign_member: int | None = Field(None, description="Index of the member in the campaign design's order")


class SimulationDetail(SimulationSummary):
    scenario: dict[str, Any]
    stats: Stats
    links: dict[str, str]


class Submitted(BaseModel):
    id: str
    status: StatusName
    location: str


class SimulationPage(BaseModel):
    items: list[SimulationSummary]
    total: int
    limit: int
    offset: int
    next: str | None = Field(None, description="Path of the next page, if any")


# ------------------------------------------------------------------------------------------------ campaigns


class Counts(BaseModel):
    queued: int
    running: int
    succeeded: int
    failed: int
    cancelled: int


class Timing(BaseModel):
    created_at: datetime
    started_at: datetime | None = Field(None, description="When the first member started")
    finished_at: datetime | None = Field(None, description="When the last member finished")
    elapsed: float | None = Field(None, description="From the first start to the last finish (or now) [s]")
    members_per_second: float | None = Field(None, description="Finished members over elapsed time [1/s]")


class CampaignStatus(BaseModel):
    id: str
    name: str
    kind: Literal["grid", "one_at_a_time", "monte_carlo", "latin_hypercube"]
    status: Literal["queued", "running", "succeeded", "completed", "failed", "cancelled"] = Field(
        ..., description="succeeded: all members succeeded; completed: all finished, some failed; failed: all "
        "failed; cancelled: cancelled by request (members that had not started are cancelled)"
    )
    members: int = Field(..., description="Number of members [-]")
    chunk_size: int = Field(..., description="Members per worker task [-]")
    progress: float = Field(..., description="Fraction of members finished [-]")
    counts: Counts
    timing: Timing
    varied_paths: list[str]
    links: dict[str, str]


class CampaignSubmitted(BaseModel):
    id: str
    status: str
    members: int
    location: str


class CampaignPage(BaseModel):
    items: list[CampaignStatus]
    total: int
    limit: int
    offset: int


# -------------------------------------------------------------------------------------- rows to responses


def _common(row: Simulation) -> dict[str, Any]:
    return {
        "id": row.id,
        "status": row.status,
        "progress": row.progress,
        "created_at": row.created_at,
        "started_at": row.started_at,
        "finished_at": row.finished_at,
        "inputs": Inputs(
            engine=row.engine,
            material=row.material,
            knots_per_side=row.knots_per_side,
            net_side=row.net_side,
            mesh_length=row.mesh_length,
            cable_diameter=row.cable_diameter,
            bullet_mass=row.bullet_mass,
            speed=row.speed,
            shooting_angle=row.shooting_angle,
            t_end=row.t_end,
        ),
        "metrics": row.metrics,
        "error": ErrorInfo(message=row.error, field=row.error_field) if row.error else None,
        "campaign_id": row.campaign_id,
        "campaign_member": row.campaign_member,
    }


def summary(row: Simulation) -> SimulationSummary:
    return SimulationSummary(**_common(row))


def detail(row: Simulation) -> SimulationDetail:
    base = f"/v1/simulations/{row.id}"
    return SimulationDetail(
        **_common(row),
        scenario=row.scenario,
        stats=Stats(wall_time=row.wall_time, steps=row.steps, time_step=row.time_step, attempts=row.attempts),
        links={"self": base, "timeseries": f"{base}/timeseries", "snapshots": f"{base}/snapshots"},
    )


class KeyRequest(BaseModel):
    """A new API key."""

    team: str = Field(..., min_length=1, max_length=100, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                      description="The team whose work the key sees and submits")
    admin: bool = Field(False, description="May create, list and revoke keys")
    note: str | None = Field(None, max_length=200, description="Who holds the key, what for")


class KeyInfo(BaseModel):
    """An API key as listed: never the key itself, only its first characters."""

    id: str
    team: str
    admin: bool
    prefix: str = Field(..., description="First characters of the key, to recognise it")
    note: str | None = None
    created_at: datetime
    revoked_at: datetime | None = None


class KeyCreated(KeyInfo):
    key: str = Field(..., description="The key: shown this once, stored only as a hash")


def key_info(row) -> KeyInfo:
    return KeyInfo(id=row.id, team=row.team, admin=row.admin, prefix=row.prefix, note=row.note,
                   created_at=row.created_at, revoked_at=row.revoked_at)
