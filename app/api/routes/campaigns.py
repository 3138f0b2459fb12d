"""``/v1/campaigns``: batch studies. Submit a design over a base scenario; follow its progress; read one
row per member (JSON, CSV or Parquet) and the sensitivity table; cancel what has not run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse
from fastapi.routing import APIRoute
from sqlalchemy import func, select

from app.api.auth import AUTH_RESPONSES, Access, CallerDep
from app.api.deps import SessionDep, SettingsDep, answered
from app.api.responses import json_response
from app.api.schemas import (
    CampaignPage,
    CampaignStatus,
    CampaignSubmitted,
    CaptureSummary,
    Counts,
    ResultsPage,
    Sensitivity,
    Timing,
)
from app.core.errors import Problem
from app.db.models import Campaign
from app.db.statuses import SimulationStatusName
from app.services import campaigns as service
from app.services import idempotency, purge
from app.services.queries import MAX_OFFSET, check_page_size
from sim.campaign.designs import CampaignSpec, field_location


class _CampaignRoute(APIRoute):
    """Report a design error at its place in the request (``design.sweeps...``): pydantic puts the
    discriminator's value into the location (``design.one_at_a_time.sweeps...``), which is not a field."""

    def get_route_handler(self) -> Callable:
        handler = super().get_route_handler()

        async def route_handler(request: Request) -> Response:
            try:
                return await handler(request)
            except RequestValidationError as error:
                cleaned = [{**item, "loc": field_location(item.get("loc", ()))} for item in error.errors()]
                raise RequestValidationError(cleaned, body=error.body) from None

        return route_handler


router = APIRouter(prefix="/campaigns", tags=["campaigns"], route_class=_CampaignRoute, responses=AUTH_RESPONSES)

CONFLICT = {409: {"description": "Not in a state that allows this (problem+json)"}}


def _campaign(session, campaign_id: str, access: Access) -> Campaign:
    campaign = session.get(Campaign, campaign_id)
    if campaign is None or not access.sees(campaign.team):  # another team's campaign does not exist for this key
        raise Problem(404, "Not found", f"no campaign {campaign_id}", kind="not-found", field="id")
    return campaign


def _status(session, campaign: Campaign) -> CampaignStatus:
    counts = service.refresh_status(session, campaign) if campaign.finished_at is None else service.counts(
        session, campaign.id
    )
    timing = service.timing(session, campaign.id)
    started = timing["started_at"]
    finished = campaign.finished_at
    done = counts["succeeded"] + counts["failed"] + counts["cancelled"]
    elapsed = rate = None
    if started is not None:
        from app.db.models import utcnow

        end = finished or utcnow()
        elapsed = max((end - started).total_seconds(), 0.0)
        ran = counts["succeeded"] + counts["failed"]
        rate = ran / elapsed if elapsed > 0 else None
    base = f"/v1/campaigns/{campaign.id}"
    return CampaignStatus(
        id=campaign.id,
        name=campaign.name,
        kind=campaign.kind,
        status=campaign.status,
        members=campaign.member_count,
        chunk_size=campaign.chunk_size,
        progress=done / campaign.member_count if campaign.member_count else 1.0,
        counts=Counts(**counts),
        timing=Timing(created_at=campaign.created_at, started_at=started, finished_at=finished, elapsed=elapsed,
                      members_per_second=rate),
        varied_paths=list(campaign.varied_paths),
        links={"self": base, "results": f"{base}/results", "sensitivity": f"{base}/sensitivity",
               "simulations": f"/v1/simulations?campaign_id={campaign.id}"},
    )


@router.post(
    "",
    status_code=202,
    response_model=CampaignSubmitted,
    operation_id="campaigns-create",
    summary="Submit a campaign",
    responses={422: {"description": "Invalid design or member, or beyond the campaign limits (problem+json)"}},
)
def submit_campaign(
    spec: CampaignSpec,
    session: SessionDep,
    settings: SettingsDep,
    response: Response,
    caller: CallerDep,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key", description=idempotency.HELP)] = None,
):
    """Expand the design over the base scenario, check its size (members, then total work) and every
    member before anything is queued, store one simulation per member and queue them in chunks. Answers
    202 with the id; ``Location`` is where to poll."""
    access = caller.access_in(session)
    answer = service.submit_campaign(session, settings, spec, idempotency_key, team=access.team)
    location = f"/v1/campaigns/{answer.id}"
    response.headers["Location"] = location
    if answer.replayed:
        response.headers["Idempotent-Replayed"] = "true"
    return CampaignSubmitted(id=answer.id, status=answer.status, members=answer.members, location=location)


@router.get("", response_model=CampaignPage, operation_id="campaigns-list", summary="List campaigns")
def list_campaigns(
    session: SessionDep,
    settings: SettingsDep,
    caller: CallerDep,
    name: Annotated[str | None, Query(max_length=200, description="Exact campaign name")] = None,
    kind: Annotated[Literal["grid", "one_at_a_time", "monte_carlo", "latin_hypercube"] | None, Query()] = None,
    limit: Annotated[int, Query(description="Page size, 1 to TETHERNET_MAX_PAGE_SIZE",
                                json_schema_extra={"minimum": 1})] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_OFFSET)] = 0,
):
    """Newest first."""
    access = caller.access_in(session)
    check_page_size(limit, settings.max_page_size)
    statement = access.scoped(select(Campaign), Campaign.team)
    if name is not None:
        statement = statement.where(Campaign.name == name)
    if kind is not None:
        statement = statement.where(Campaign.kind == kind)
    total = session.execute(select(func.count()).select_from(statement.subquery())).scalar_one()
    rows = session.execute(
        statement.order_by(Campaign.created_at.desc(), Campaign.id).limit(limit).offset(offset)
    ).scalars()
    return answered(session, json_response(CampaignPage(items=[_status(session, c) for c in rows], total=total,
                                                        limit=limit, offset=offset)))


@router.get("/{campaign_id}", response_model=CampaignStatus, operation_id="campaigns-get",
            summary="A campaign's status")
def get_campaign(campaign_id: str, session: SessionDep, caller: CallerDep):
    """Status, member counts (queued, running, succeeded, failed, cancelled) and timing."""
    access = caller.access_in(session)
    return answered(session, json_response(_status(session, _campaign(session, campaign_id, access))))


@router.delete(
    "/{campaign_id}",
    response_model=CampaignStatus,
    operation_id="campaigns-cancel",
    summary="Cancel a campaign, or purge a finished one",
    responses={204: {"description": "Purged (with ``purge=true``)"}, **CONFLICT},
)
def cancel_campaign(
    campaign_id: str,
    session: SessionDep,
    caller: CallerDep,
    purge_: Annotated[
        bool, Query(alias="purge", description="Remove the finished campaign with its members instead of cancelling")
    ] = False,
):
    """Cancel every member that has not started; running members finish and are kept. With
    ``purge=true``, remove the campaign, its members and their outputs for good (204); a campaign with
    members queued or running answers 409 (cancel it first)."""
    access = caller.access_in(session)
    campaign = _campaign(session, campaign_id, access)
    if purge_:
        purge.purge_campaign(session, campaign)
        return Response(status_code=204)
    service.cancel_campaign(session, campaign)
    return answered(session, json_response(_status(session, campaign)))


Format = Annotated[
    Literal["json", "csv", "parquet"] | None, Query(description="json, csv or parquet; default from Accept")
]


def _format(format: str | None, request: Request, allowed=("json", "csv", "parquet")) -> str:
    if format is not None:
        if format not in allowed:
            message = f"{format!r} is not offered here; allowed: {', '.join(allowed)}"
            raise Problem(422, "Invalid input", f"format: {message}", kind="invalid-input", field="format",
                          errors=[{"field": "format", "message": message, "type": "literal_error"}])
        return format
    accept = request.headers.get("accept", "")
    if "text/csv" in accept:
        return "csv"
    if "parquet" in accept and "parquet" in allowed:
        return "parquet"
    return "json"


@router.get(
    "/{campaign_id}/results",
    response_model=ResultsPage,
    operation_id="campaigns-results",
    summary="One row per member (JSON, CSV or Parquet)",
    responses={200: {"content": {
        "text/csv": {"schema": {"type": "string"}},
        "application/vnd.apache.parquet": {"schema": {"type": "string", "format": "binary"}},
    }}},
)
def results(
    campaign_id: str,
    session: SessionDep,
    settings: SettingsDep,
    request: Request,
    caller: CallerDep,
    format: Format = None,
    status: Annotated[SimulationStatusName | None,
                      Query(description="Only members with this status")] = None,
    limit: Annotated[int | None, Query(description="JSON page size, 1 to TETHERNET_MAX_PAGE_SIZE (CSV and "
                                                   "Parquet: all)", json_schema_extra={"minimum": 1})] = None,
    offset: Annotated[int, Query(ge=0, le=MAX_OFFSET, description="JSON rows to skip")] = 0,
):
    """Member index, status, swept path (one-at-a-time), the varied inputs by dotted path (materials by
    name), every scalar output of the run (names of ``tethernet run --json``; SI units), the error of a
    failed member, its wall time [s] and its simulation id. Members not run yet have empty outputs."""
    access = caller.access_in(session)
    campaign = _campaign(session, campaign_id, access)
    kind = _format(format, request)
    columns = service.result_columns(campaign)
    if kind == "json" or (limit is not None and limit < 1):  # below 1 refused in every format; JSON pages capped
        check_page_size(limit, settings.max_page_size)
    if kind == "json":
        page = limit or settings.max_page_size
        rows = service.results_rows(session, campaign, status=status, limit=page, offset=offset)
        total = campaign.member_count if status is None else service.counts(session, campaign.id)[status]
        following = None
        if offset + len(rows) < total:
            following = f"/v1/campaigns/{campaign_id}/results?format=json&limit={page}&offset={offset + page}"
            if status:
                following += f"&status={status}"
        return JSONResponse({"columns": columns, "items": rows, "total": total, "limit": page, "offset": offset,
                             "next": following})
    rows = service.results_rows(session, campaign, status=status)
    filename = f"campaign-{campaign_id}-results"
    if kind == "csv":
        return PlainTextResponse(service.to_csv(rows, columns), media_type="text/csv",
                                 headers={"Content-Disposition": f'attachment; filename="{filename}.csv"'})
    return Response(service.to_parquet(rows, columns), media_type="application/vnd.apache.parquet",
                    headers={"Content-Disposition": f'attachment; filename="{filename}.parquet"'})


@router.get(
    "/{campaign_id}/sensitivity",
    response_model=Sensitivity,
    operation_id="campaigns-sensitivity",
    summary="Sensitivity of each output to each input",
    responses={200: {"content": {"text/csv": {"schema": {"type": "string"}}}}},
)
def sensitivity(campaign_id: str, session: SessionDep, request: Request, caller: CallerDep,
                format: Annotated[Literal["json", "csv"] | None, Query(description="json or csv")] = None):
    """One-at-a-time designs: rows ``{material, input, output, dependency, input_start, input_end,
    output_start, output_end}`` with ``dependency = (dO/O_1)/(dI/I_1)`` between the sweep's first and last
    value (SPEC section 8), a fraction (-0.3561 is -35.61 %), per material. Sampled designs and grids:
    rows ``{material, input, output, src, spearman, spearman_pvalue, r2, samples}`` (standardised
    regression coefficient, Spearman rank correlation). Computed from the members that succeeded so far."""
    access = caller.access_in(session)
    campaign = _campaign(session, campaign_id, access)
    method, rows = service.sensitivity(session, campaign)
    if _format(format, request, ("json", "csv")) == "csv":
        return PlainTextResponse(service.to_csv(rows), media_type="text/csv", headers={
            "Content-Disposition": f'attachment; filename="campaign-{campaign_id}-sensitivity.csv"'})
    counts = service.counts(session, campaign.id)
    return answered(session, json_response(Sensitivity(
        campaign_id=campaign_id, method=method, complete=campaign.finished_at is not None,
        members_succeeded=counts["succeeded"], items=rows,
    )))


@router.get("/{campaign_id}/capture", response_model=CaptureSummary, operation_id="campaigns-capture",
            summary="Capture probability per group")
def capture(campaign_id: str, session: SessionDep, caller: CallerDep):
    """Campaigns of runs with a target: per ``for_each`` group (one group without), ``members``, ``counted``
    (n: members that succeeded with a capture outcome), ``captured`` (k), ``probability`` k/n and its 95 %
    Wilson score ``interval`` (SPEC section 9), ``not_counted`` (failed, or no target), ``outcomes`` (of the
    n, per capture outcome) and ``undecided`` (of the n, not decided by ``numerics.t_end``: counted as not
    captured). Computed from the members that succeeded so far."""
    access = caller.access_in(session)
    campaign = _campaign(session, campaign_id, access)
    items = service.capture_probability(session, campaign)
    return answered(session, json_response(CaptureSummary(
        campaign_id=campaign_id, complete=campaign.finished_at is not None, items=items,
    )))
