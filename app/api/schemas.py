"""Request and response bodies of the API: simulations, their outputs, campaigns, keys, health, and the
problem document of every error (RFC 9457). This module imports only pydantic and the status values
(:mod:`app.db.statuses`, plain Python; the ORM rows are duck-typed), so that the Python client
(:mod:`tethernet_client`) shares these models without the server's packages. ``metrics`` is typed in the
OpenAPI document by ``sim.result.Metrics`` (``app.api.openapi``)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.db.statuses import CampaignStatusName, SimulationStatusName

if TYPE_CHECKING:
    from app.db.models import Simulation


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
    wall_time: float | None = Field(
        None, description="Wall time of the run and of the runs its accuracy guarantee took (companion, "
        "refinements, verification) [s]",
    )
    steps: int | None = None
    time_step: float | None = Field(None, description="Integration step used [s]")
    attempts: int = Field(..., description="Times a worker started this job")


class SimulationSummary(BaseModel):
    id: str
    status: SimulationStatusName
    progress: float = Field(..., description="Fraction of numerics.t_end simulated [-]")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    inputs: Inputs
    metrics: dict[str, Any] | None = Field(
        None, description="The run's metrics (names as in `tethernet run --json`; schema Metrics), once succeeded"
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
    status: SimulationStatusName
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
    status: CampaignStatusName = Field(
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
    admin: bool = Field(False, strict=True, description="May create, list and revoke keys (true or false)")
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


class KeyPage(BaseModel):
    """The API keys (newest first)."""

    items: list[KeyInfo]


class KeyCreated(KeyInfo):
    key: str = Field(..., description="The key: shown this once, stored only as a hash")


def key_info(row) -> KeyInfo:
    return KeyInfo(id=row.id, team=row.team, admin=row.admin, prefix=row.prefix, note=row.note,
                   created_at=row.created_at, revoked_at=row.revoked_at)


class TimeSeries(BaseModel):
    """Every output sample of a succeeded run, column by column."""

    simulation_id: str
    frame: str = Field(..., description="Frame and origin of the positions and velocities")
    sample_count: int = Field(..., description="Samples per column [-]")
    units: dict[str, str] = Field(..., description="Unit of each column (SI; '-' for a ratio)")
    columns: dict[str, list[float]] = Field(
        ..., description="time [s], area [m^2], area_rate [m^2/s], com_* [m, m/s], bullet* [m], tension [N], "
        "strain [-], energy_* [J]: one value per sample"
    )


class Snapshots(BaseModel):
    """Positions of every point of the net at a few instants, for 3D views."""

    simulation_id: str
    frame: str
    units: dict[str, str]
    time: list[float] = Field(..., description="Instant of each snapshot [s]")
    points: list[list[list[float]]] = Field(..., description="points[s][p] = (x, y, z) of point p at time[s] [m]")
    polylines: list[list[int]] = Field(..., description="Point indices of each cable, knot to knot")


class HealthPart(BaseModel):
    ok: bool
    detail: str = Field(..., description="'ok', or why this part is not (never a host, port or driver message)")


class HealthWorkers(HealthPart):
    live: int = Field(..., description="Workers whose heartbeat is younger than TETHERNET_LEASE_SECONDS [-]")
    processes: int = Field(0, description="Their pool processes: how many runs can go at once [-]")


class HealthQueue(HealthPart):
    queued: int = Field(..., description="Jobs waiting for a worker [-]")
    oldest_queued_age: float | None = Field(None, description="How long the oldest queued job has waited [s]")


class ReadinessResponse(BaseModel):
    """Whether this API process can take and answer requests: its database and its broker answer."""

    status: Literal["ok", "degraded"] = Field(..., description="ok when every part is ok")
    mode: Literal["embedded", "distributed"] = Field(
        ..., description="embedded: SQLite files in TETHERNET_DATA_DIR; distributed: the configured servers"
    )
    database: HealthPart
    broker: HealthPart


class HealthResponse(ReadinessResponse):
    """Whether the service can reach its database and its broker, and whether queued jobs have a live
    worker to run them."""

    workers: HealthWorkers | None = Field(None, description="Absent when the database is unreachable")
    queue: HealthQueue | None = Field(None, description="Absent when the database is unreachable")


class ProblemItem(BaseModel):
    field: str = Field(..., description="Dotted path of the offending input, e.g. net.knots_per_side; (body) "
                       "for the body as a whole")
    message: str
    type: str | None = Field(None, description="Kind of error, e.g. less_than_equal, work_limit")
    input: str | float | int | bool | None = Field(None, description="A short excerpt of the offending input")


class ProblemDocument(BaseModel):
    """An error (RFC 9457 problem details, ``application/problem+json``)."""

    type: str = Field(..., description="URI of the kind of problem, or about:blank")
    title: str
    status: int = Field(..., description="The HTTP status code")
    detail: str = Field(..., description="What went wrong; for invalid input '<field>: <message>'")
    instance: str | None = Field(None, description="Path of the request")
    field: str | None = Field(None, description="Dotted path of the (first) input to change")
    errors: list[ProblemItem] | None = Field(None, description="Every invalid input (at most 20)")


class ResultsPage(BaseModel):
    """One row per member of a campaign (JSON format), a page at a time."""

    columns: list[str] = Field(..., description="The keys of each row, in table order")
    items: list[dict[str, str | float | int | bool | list[float] | dict[str, Any] | None]] = Field(
        ..., description="member, status, sweep, the varied inputs by dotted path (a vector as a list, a whole "
        "section as an object, a material by its name), every scalar output (SI), error, wall_time [s], "
        "simulation_id; outputs are null until the member has succeeded; estimated_error and numerical_error are "
        "objects (each metric's relative error [-])"
    )
    total: int
    limit: int
    offset: int
    next: str | None = Field(None, description="Path of the next page, if any")


class SensitivityRow(BaseModel):
    """One input-output pair. One-at-a-time designs fill ``dependency`` and the sweep's ends; sampled
    designs and grids fill ``src``, ``spearman``, ``spearman_pvalue``, ``r2`` and ``samples``. Other
    grouping inputs of the design (its ``for_each`` paths) appear as extra keys."""

    model_config = ConfigDict(extra="allow")

    material: str | None = None
    input: str = Field(..., description="Dotted path of the input")
    output: str = Field(..., description="Name of the output (as in the metrics)")
    dependency: float | None = Field(None, description="(dO/O_1)/(dI/I_1) over the sweep, a fraction [-]")
    input_start: float | None = None
    input_end: float | None = None
    output_start: float | None = None
    output_end: float | None = None
    src: float | None = Field(None, description="Standardised regression coefficient [-]")
    spearman: float | None = Field(None, description="Spearman rank correlation [-]")
    spearman_pvalue: float | None = None
    r2: float | None = Field(None, description="R^2 of the linear regression [-]")
    samples: int | None = Field(None, description="Members used [-]")


class Sensitivity(BaseModel):
    campaign_id: str
    method: Literal["dependency", "src_spearman"] = Field(
        ..., description="dependency (one-at-a-time designs) or src_spearman (sampled designs and grids)"
    )
    complete: bool = Field(..., description="Whether every member has finished")
    members_succeeded: int
    items: list[SensitivityRow]


class CaptureGroup(BaseModel):
    """The capture probability of one ``for_each`` group of a campaign (one group without ``for_each``)."""

    group: dict[str, Any] = Field(..., description="The group's values by dotted path (empty without for_each)")
    members: int = Field(..., description="Members of the group [-]")
    counted: int = Field(..., description="n: members that succeeded with a capture outcome [-]")
    captured: int = Field(..., description="k: members whose net captured the target [-]")
    not_counted: int = Field(..., description="Members failed, not run yet, or without a target [-]")
    probability: float | None = Field(None, description="k / n, null while n = 0 [-]")
    interval: tuple[float, float] | None = Field(None, description="95 % Wilson score interval of the probability [-]")
    outcomes: dict[str, int] = Field(
        default_factory=dict,
        description="Of the n counted: members per capture outcome (captured, passed, bounced, undecided) [-]",
    )
    undecided: int = Field(
        0,
        description="Of the n counted: members whose capture was not decided by numerics.t_end. They count as not "
        "captured (the probability is that of a capture by t_end); a longer t_end could turn them into captures [-]",
    )
    confirmed: int = Field(
        0,
        description="Of the n counted: members whose capture outcome every run of their accuracy guarantee reached "
        "too (metrics.capture_outcome_confirmed); the others' outcomes rest on one run or on runs that disagreed [-]",
    )


class CaptureSummary(BaseModel):
    """Capture probability per group, from the members that succeeded so far."""

    campaign_id: str
    complete: bool = Field(..., description="Whether every member has finished")
    items: list[CaptureGroup]
