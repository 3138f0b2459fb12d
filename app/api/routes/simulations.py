"""``/v1/simulations``: submit, read, list, cancel; time series and snapshots of a finished run."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Header, Query, Request, Response
from fastapi.responses import JSONResponse, StreamingResponse
from sqlalchemy.orm import defer

from app.api.auth import AUTH_RESPONSES, Access, CallerDep
from app.api.deps import SessionDep, SettingsDep, answered
from app.api.query_model import query_model
from app.api.responses import json_response
from app.api.schemas import (
    SimulationDetail,
    SimulationPage,
    Snapshots,
    Submitted,
    TimeSeries,
    detail,
    summary,
)
from app.core.errors import Problem
from app.db.models import Simulation, SimulationOutput
from app.db.statuses import SimulationStatus
from app.services import idempotency, outputs, purge, submission
from app.services.queries import DETAIL, ListQuery, list_simulations
from sim import Scenario

router = APIRouter(prefix="/simulations", tags=["simulations"], responses=AUTH_RESPONSES)

CONFLICT = {409: {"description": "Not in a state that allows this (problem+json)"}}


def _row(session, simulation_id: str, access: Access) -> Simulation:
    return _visible(session.get(Simulation, simulation_id), simulation_id, access)


def _visible(row, simulation_id: str, access: Access):
    if row is None or not access.sees(row.team):  # another team's run does not exist for this key
        raise Problem(404, "Not found", f"no simulation {simulation_id}", kind="not-found", field="id")
    return row


@router.post(
    "",
    status_code=202,
    response_model=Submitted,
    operation_id="simulations-create",
    summary="Submit a scenario",
    responses={422: {"description": "Invalid input or beyond the work limits (problem+json)"}},
)
def submit_simulation(
    scenario: Scenario,
    session: SessionDep,
    settings: SettingsDep,
    caller: CallerDep,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key", description=idempotency.HELP)] = None,
):
    """Store the scenario as a ``queued`` simulation and queue it for a worker. Answers 202 with the id;
    ``Location`` is where to poll."""
    answer = submission.submit(session, settings, scenario, idempotency_key,
                               owner=lambda db: caller.access_in(db).team)
    headers = {"Location": answer.location}
    if answer.replayed:
        headers["Idempotent-Replayed"] = "true"
    return json_response(Submitted(id=answer.id, status=answer.status, location=answer.location), 202, headers)


_LIST_QUERY = query_model(ListQuery)


@router.get("", response_model=SimulationPage, operation_id="simulations-list", summary="List simulations",
            openapi_extra=_LIST_QUERY.openapi_extra)
def list_all(
    query: Annotated[ListQuery, Depends(_LIST_QUERY.dependency)], session: SessionDep, settings: SettingsDep,
    request: Request, caller: CallerDep,
):
    """Filter on engine, material, status and ranges of inputs and metrics (``<column>_min``,
    ``<column>_max``, inclusive), sort, and page through the results."""
    access = caller.access_in(session)
    rows, total = list_simulations(session, query, settings.max_page_size, access)
    following = None
    if query.offset + len(rows) < total:
        following = str(request.url.include_query_params(offset=query.offset + query.limit, limit=query.limit))
        following = following[len(str(request.base_url)) - 1 :]
    return answered(session, json_response(SimulationPage(
        items=[summary(row) for row in rows], total=total, limit=query.limit, offset=query.offset, next=following
    )))


@router.get(
    "/{simulation_id}", response_model=SimulationDetail, operation_id="simulations-get", summary="One simulation"
)
async def get_one(simulation_id: str, caller: CallerDep):
    """Status, progress, the scenario and, once succeeded, the metrics (names of ``tethernet run --json``)."""
    access, row = await caller.read_row(DETAIL, {"id": simulation_id})
    return json_response(detail(_visible(row, simulation_id, access)))


@router.delete(
    "/{simulation_id}",
    response_model=SimulationDetail,
    operation_id="simulations-cancel",
    summary="Cancel a simulation, or purge a finished one",
    responses={204: {"description": "Purged (with ``purge=true``)"}, **CONFLICT},
)
def cancel(
    simulation_id: str,
    session: SessionDep,
    caller: CallerDep,
    purge_: Annotated[
        bool, Query(alias="purge", description="Remove the finished run and its outputs instead of cancelling")
    ] = False,
):
    """Cancel a queued or running simulation (a running one stops at its next progress report, within
    about a second); a finished one answers 409. With ``purge=true``, remove a finished simulation and its
    outputs for good (204); a queued or running one answers 409 (cancel it first), and so does a campaign
    member (purge its campaign)."""
    access = caller.access_in(session)
    row = _row(session, simulation_id, access)
    if purge_:
        purge.purge_simulation(session, row)
        return Response(status_code=204)
    if row.status != SimulationStatus.cancelled and not submission.cancel(session, simulation_id):
        session.refresh(row)
        raise Problem(
            409,
            "Already finished",
            f"simulation {simulation_id} is {row.status}; it cannot be cancelled",
            kind="already-finished",
        )
    session.expire_all()
    return detail(_row(session, simulation_id, access))


def _outputs(session, simulation_id: str, access: Access, *columns) -> SimulationOutput:
    row = _row(session, simulation_id, access)
    if row.status != SimulationStatus.succeeded:
        raise Problem(
            409,
            "No outputs yet",
            f"simulation {simulation_id} is {row.status}; outputs exist once it has succeeded",
            kind="no-outputs",
        )
    output = session.get(
        SimulationOutput, simulation_id, options=[defer(getattr(SimulationOutput, c)) for c in columns]
    )
    if output is None:
        raise Problem(404, "Not found", f"simulation {simulation_id} has no stored outputs", kind="not-found")
    return output


@router.get(
    "/{simulation_id}/timeseries",
    response_model=TimeSeries,
    operation_id="simulations-timeseries",
    summary="Time series (JSON or CSV)",
    responses={200: {"content": {"text/csv": {"schema": {"type": "string"}}}}, **CONFLICT},
)
def timeseries(
    simulation_id: str,
    session: SessionDep,
    request: Request,
    caller: CallerDep,
    format: Annotated[Literal["json", "csv"] | None, Query(description="json or csv; default from Accept")] = None,
    offset: Annotated[int, Query(ge=0, description="First sample to return [-]")] = 0,
    limit: Annotated[int | None, Query(ge=1, description="Most samples to return; default all [-]")] = None,
):
    """Every output sample (``numerics.output_interval`` apart): area, centre of mass, bullets, largest
    tension and strain, energies. LVLH frame, SI units (listed under ``units``). Streamed; ``offset`` and
    ``limit`` page through a long series (``sample_count`` is the total)."""
    access = caller.access_in(session)
    output = _outputs(session, simulation_id, access, "snapshots")
    wants_csv = format == "csv" or (format is None and "text/csv" in request.headers.get("accept", ""))
    if wants_csv:
        return StreamingResponse(
            outputs.timeseries_csv(output.timeseries, offset, limit),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{simulation_id}-timeseries.csv"'},
        )
    return StreamingResponse(outputs.timeseries_json(simulation_id, output.timeseries, offset, limit),
                             media_type="application/json")


@router.get(
    "/{simulation_id}/snapshots",
    response_model=Snapshots,
    operation_id="simulations-snapshots",
    summary="Net snapshots for 3D views",
    responses=CONFLICT,
)
def snapshots(simulation_id: str, session: SessionDep, caller: CallerDep):
    """``points[s][p]`` is point ``p`` of the net at ``time[s]`` (LVLH, m, rounded to 1 µm); each row of
    ``polylines`` lists the points of one cable, knot to knot."""
    access = caller.access_in(session)
    output = _outputs(session, simulation_id, access, "timeseries")
    return answered(session, JSONResponse(outputs.snapshots_json(simulation_id, output.snapshots)))
