"""Listing simulations: filters on the indexed columns, sorting, pagination."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, create_model
from sqlalchemy import bindparam, func, select
from sqlalchemy.orm import Session

from app.core.errors import Problem
from app.db.models import Simulation
from app.db.statuses import SimulationStatusName

RANGE_COLUMNS: dict[str, str] = {
    # inputs
    "speed": "shooting speed [m/s]",
    "shooting_angle": "shooting angle [deg]",
    "bullet_mass": "bullet mass [kg]",
    "net_side": "net side (N - 1) l0 [m]",
    "knots_per_side": "knots per side N [-]",
    "mesh_length": "mesh length l0 [m]",
    "cable_diameter": "cable diameter [m]",
    "t_end": "simulated time bound [s]",
    # metrics
    "max_area": "maximum area [m^2]",
    "deployment_time": "deployment time [s]",
    "travelling_distance": "travelling distance [m]",
    "effective_period": "effective period [s]",
    "peak_tension": "largest cable tension [N]",
    "peak_strain": "largest cable strain [-]",
    "energy_balance_error": "energy balance error [-]",
    "com_speed": "centre-of-mass speed at the deployment time [m/s]",
    "capture_time": "capture time [s]",
    "first_contact_time": "first net-target contact [s]",
    "area_at_first_contact": "bullet area at the first contact [m^2]",
    "peak_contact_force": "largest total contact force on the target [N]",
    "target_delta_v": "velocity change of the target from the contact [m/s]",
    "wall_time": "integration wall time [s]",
}
"""Columns with ``<name>_min`` / ``<name>_max`` filters (inclusive)."""

MAX_OFFSET = 1_000_000_000
"""Largest ``offset`` of a list request (a database's integers end at 2^63; no table here comes near) [-]."""

SORTABLE = ("created_at", "started_at", "finished_at", "status", "engine", "material", *RANGE_COLUMNS)


class _BaseQuery(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    engine: str | None = Field(None, description="Engine: mass_spring or ancf")
    material: str | None = Field(None, description="Material name, e.g. kevlar")
    campaign_id: str | None = Field(None, max_length=36, description="Only the members of this campaign")
    include_members: bool = Field(
        False, description="Also list campaign members (hidden by default; `campaign_id` selects one campaign's)"
    )
    status: SimulationStatusName | None = None
    cable_broken: bool | None = Field(None, description="Whether a cable passed its elongation at break")
    capture_in_window: bool | None = Field(None, description="Whether the capture fell in the effective period")
    converged: bool | None = Field(None, description="Whether the accuracy guarantee held (metrics.converged)")
    effective_period_complete: bool | None = Field(
        None, description="Whether the effective window closed before the run ended"
    )
    peak_found: bool | None = Field(None, description="Whether the area peaked within the run")
    captured: bool | None = Field(None, description="Whether the net captured the target (runs with a target)")
    capture_outcome: Literal["captured", "passed", "bounced", "undecided"] | None = Field(
        None, description="The capture decision (runs with a target)"
    )
    capture_outcome_confirmed: bool | None = Field(
        None, description="Whether the runs compared with the result reached its capture outcome "
        "(metrics.capture_outcome_confirmed; runs with a target, stored since migration 0007)"
    )
    sort: str = Field(
        "-created_at",
        max_length=500,
        description="Comma-separated columns, '-' for descending, e.g. '-max_area,speed'; allowed: "
        + ", ".join(SORTABLE),
    )
    # No fixed bounds on limit: the service's page size range is checked by check_page_size, so that every
    # page too small or too large answers the same message with the whole range ("minimum" for the schema).
    limit: int = Field(50, description="Page size, 1 to TETHERNET_MAX_PAGE_SIZE (default 500)",
                       json_schema_extra={"minimum": 1})
    offset: int = Field(0, ge=0, le=MAX_OFFSET, description="Rows to skip")


def _range_fields() -> dict:
    fields = {}
    for name, what in RANGE_COLUMNS.items():
        fields[f"{name}_min"] = (float | None, Field(None, description=f"Smallest {what}"))
        fields[f"{name}_max"] = (float | None, Field(None, description=f"Largest {what}"))
    return fields


ListQuery = create_model("ListQuery", __base__=_BaseQuery, **_range_fields())


def _ordering(sort: str):
    order = []
    for raw in sort.split(","):
        key = raw.strip()
        if not key:
            continue
        descending = key.startswith("-")
        name = key[1:] if key[0] in "+-" else key  # one sign: "--max_area" is not a column
        if name not in SORTABLE:
            message = f"cannot sort by {name!r}; allowed: {', '.join(SORTABLE)}"
            raise Problem(
                422,
                "Invalid input",
                f"sort: {message}",
                kind="invalid-input",
                field="sort",
                errors=[{"field": "sort", "message": message, "type": "value_error"}],
            )
        column = getattr(Simulation, name)
        order.append(column.desc().nulls_last() if descending else column.asc().nulls_last())
    order.append(Simulation.id.asc())
    return order


def conditions(query) -> list:
    """The WHERE clauses of ``query``'s filters on ``simulations``."""
    where = []
    for name in ("engine", "material", "campaign_id", "status", "cable_broken", "capture_in_window", "converged",
                 "effective_period_complete", "peak_found", "captured", "capture_outcome",
                 "capture_outcome_confirmed"):
        value = getattr(query, name)
        if value is not None:
            where.append(getattr(Simulation, name) == value)
    if query.campaign_id is None and not query.include_members:
        where.append(Simulation.campaign_id.is_(None))
    for name in RANGE_COLUMNS:
        low, high = getattr(query, f"{name}_min"), getattr(query, f"{name}_max")
        column = getattr(Simulation, name)
        if low is not None:
            where.append(column >= low)
        if high is not None:
            where.append(column <= high)
    return where


def check_page_size(limit: int | None, max_page_size: int) -> None:
    """422 naming ``limit`` and the range 1 to ``TETHERNET_MAX_PAGE_SIZE`` if a page is outside it."""
    if limit is None or 1 <= limit <= max_page_size:
        return
    shown = limit if abs(limit) < 10**15 else f"{limit:.3g}"
    above = limit > max_page_size
    side = "above the largest" if above else "below the smallest"
    message = f"{shown} is {side} page size; allowed: 1 to {max_page_size}"
    raise Problem(
        422,
        "Invalid input",
        f"limit: {message}",
        kind="invalid-input",
        field="limit",
        errors=[{"field": "limit", "message": message, "type": "less_than_equal" if above else "greater_than_equal"}],
    )


def list_simulations(session: Session, query, max_page_size: int, access=None) -> tuple[list, int]:
    """A page of the rows ``query`` selects, among those ``access`` (:class:`app.api.auth.Access`) sees: their
    :data:`SUMMARY_COLUMNS` (rows read like the ORM object: ``row.status``), and how many rows it selects in all."""
    check_page_size(query.limit, max_page_size)
    where = conditions(query)
    counted, page = select(func.count()).select_from(Simulation).where(*where), _SUMMARY.where(*where)
    if access is not None:
        counted, page = access.scoped(counted, Simulation.team), access.scoped(page, Simulation.team)
    total = session.execute(counted).scalar_one()
    rows = session.execute(page.order_by(*_ordering(query.sort)).limit(query.limit).offset(query.offset))
    return list(rows), total


# ------------------------------------------------------------------------------------------------ one run

SUMMARY_COLUMNS = (
    "id", "status", "progress", "created_at", "started_at", "finished_at", "engine", "material", "knots_per_side",
    "net_side", "mesh_length", "cable_diameter", "bullet_mass", "speed", "shooting_angle", "t_end", "metrics",
    "error", "error_field", "campaign_id", "campaign_member",
)
"""What ``app.api.schemas.summary`` reads of a row (an item of the list of runs): 21 of the table's 62 columns. A
page read as ORM objects (every column, the scenario's JSON among them) took 3.5-4.3 ms of CPU for 20 rows of
SQLite in process, most of a page's (twenty-fifth session)."""

DETAIL_COLUMNS = (*SUMMARY_COLUMNS, "scenario", "attempts", "steps", "time_step", "wall_time", "team")
"""What ``app.api.schemas.detail`` reads of a row, and its team (who may see it): 27 of the table's 62 columns.
The driver describes every column of a result on each query (psycopg makes an object per column), and the
metrics' scalar copies are in ``metrics`` already. Describing all of them (61 then) was a quarter of the row's read
(cProfile), about a tenth of a GET's CPU (bench/api_load.py's second pass)."""

_SUMMARY = select(*(getattr(Simulation, name) for name in SUMMARY_COLUMNS))

DETAIL = select(*(getattr(Simulation, name) for name in DETAIL_COLUMNS)).where(Simulation.id == bindparam("id"))
"""The read of one run (parameter ``id``), its rows read like the ORM object (``row.status``); on a session or a
connection, or joined to a key's look-up (``app.api.auth.Caller.read_row``). Built once: SQLAlchemy computes a
statement's cache key once per statement object."""
