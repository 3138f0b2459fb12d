"""``/v1/campaigns``: batch studies. Submit a design over a base scenario; follow its progress; read one
row per member (JSON, CSV or Parquet) and the sensitivity table; cancel what has not run."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse
from fastapi.routing import APIRoute
from pydantic import BaseModel, Field
from sqlalchemy import func, select

from app.api.deps import SessionDep, SettingsDep
from app.core.errors import Problem
from app.db.campaign_models import Campaign
from app.services import campaigns as service
from sim.campaign.designs import CampaignSpec

DESIGN_KINDS = ("grid", "one_at_a_time", "monte_carlo", "latin_hypercube")


class _CampaignRoute(APIRoute):
    """Report a design error at its place in the request (``design.sweeps...``): pydantic puts the
    discriminator's value into the location (``design.one_at_a_time.sweeps...``), which is not a field."""

    def get_route_handler(self) -> Callable:
        handler = super().get_route_handler()

        async def route_handler(request: Request) -> Response:
            try:
                return await handler(request)
            except RequestValidationError as error:
                cleaned = []
                for item in error.errors():
                    loc = list(item.get("loc", ()))
                    for k in range(len(loc) - 1):
                        if loc[k] == "design" and loc[k + 1] in DESIGN_KINDS:
                            del loc[k + 1]
                            break
                    cleaned.append({**item, "loc": tuple(loc)})
                raise RequestValidationError(cleaned, body=error.body) from None

        return route_handler


router = APIRouter(prefix="/campaigns", tags=["campaigns"], route_class=_CampaignRoute)

PROBLEM = {"model": None, "content": {"application/problem+json": {}}}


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


def _campaign(session, campaign_id: str) -> Campaign:
    campaign = session.get(Campaign, campaign_id)
    if campaign is None:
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
    summary="Submit a campaign",
    responses={422: {"description": "Invalid design or member, or beyond the campaign limits (problem+json)"},
               503: PROBLEM},
)
def submit_campaign(spec: CampaignSpec, session: SessionDep, settings: SettingsDep, response: Response):
    """Expand the design over the base scenario, check its size (members, then total work) and every
    member before anything is queued, store one simulation per member and queue them in chunks. Answers
    202 with the id; ``Location`` is where to poll."""
    campaign = service.submit_campaign(session, settings, spec)
    location = f"/v1/campaigns/{campaign.id}"
    response.headers["Location"] = location
    return CampaignSubmitted(id=campaign.id, status=campaign.status, members=campaign.member_count,
                             location=location)


@router.get("", response_model=CampaignPage, summary="List campaigns")
def list_campaigns(
    session: SessionDep,
    settings: SettingsDep,
    name: Annotated[str | None, Query(max_length=200, description="Exact campaign name")] = None,
    kind: Annotated[Literal["grid", "one_at_a_time", "monte_carlo", "latin_hypercube"] | None, Query()] = None,
    limit: Annotated[int, Query(ge=1, le=10_000, description="Page size")] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
):
    """Newest first."""
    if limit > settings.max_page_size:
        message = f"{limit} is above the largest page size; allowed: 1 to {settings.max_page_size}"
        raise Problem(422, "Invalid input", f"limit: {message}", kind="invalid-input", field="limit",
                      errors=[{"field": "limit", "message": message, "type": "less_than_equal"}])
    statement = select(Campaign)
    if name is not None:
        statement = statement.where(Campaign.name == name)
    if kind is not None:
        statement = statement.where(Campaign.kind == kind)
    total = session.execute(select(func.count()).select_from(statement.subquery())).scalar_one()
    rows = session.execute(
        statement.order_by(Campaign.created_at.desc(), Campaign.id).limit(limit).offset(offset)
    ).scalars()
    return CampaignPage(items=[_status(session, c) for c in rows], total=total, limit=limit, offset=offset)


@router.get("/{campaign_id}", response_model=CampaignStatus, summary="A campaign's status")
def get_campaign(campaign_id: str, session: SessionDep):
    """Status, member counts (queued, running, succeeded, failed, cancelled) and timing."""
    return _status(session, _campaign(session, campaign_id))


@router.delete("/{campaign_id}", response_model=CampaignStatus, summary="Cancel a campaign")
def cancel_campaign(campaign_id: str, session: SessionDep):
    """Cancel every member that has not started; running members finish and are kept."""
    campaign = _campaign(session, campaign_id)
    service.cancel_campaign(session, campaign)
    return _status(session, campaign)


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
    summary="One row per member (JSON, CSV or Parquet)",
    responses={200: {"content": {"application/json": {}, "text/csv": {}, "application/vnd.apache.parquet": {}}}},
)
def results(
    campaign_id: str,
    session: SessionDep,
    settings: SettingsDep,
    request: Request,
    format: Format = None,
    status: Annotated[Literal["queued", "running", "succeeded", "failed", "cancelled"] | None,
                      Query(description="Only members with this status")] = None,
    limit: Annotated[int | None, Query(ge=1, le=10_000, description="JSON page size (CSV and Parquet: all)")] = None,
    offset: Annotated[int, Query(ge=0, description="JSON rows to skip")] = 0,
):
    """Member index, status, swept path (one-at-a-time), the varied inputs by dotted path (materials by
    name), every scalar output of the run (names of ``tethernet run --json``; SI units), the error of a
    failed member, its wall time [s] and its simulation id. Members not run yet have empty outputs."""
    campaign = _campaign(session, campaign_id)
    kind = _format(format, request)
    columns = service.result_columns(campaign)
    if kind == "json":
        page = min(limit or settings.max_page_size, settings.max_page_size)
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
    summary="Sensitivity of each output to each input",
    responses={200: {"content": {"application/json": {}, "text/csv": {}}}},
)
def sensitivity(campaign_id: str, session: SessionDep, request: Request,
                format: Annotated[Literal["json", "csv"] | None, Query(description="json or csv")] = None):
    """One-at-a-time designs: rows ``{material, input, output, dependency, input_start, input_end,
    output_start, output_end}`` with ``dependency = (dO/O_1)/(dI/I_1)`` between the sweep's first and last
    value (SPEC section 8), a fraction (-0.3561 is -35.61 %), per material. Sampled designs and grids:
    rows ``{material, input, output, src, spearman, spearman_pvalue, r2, samples}`` (standardised
    regression coefficient, Spearman rank correlation). Computed from the members that succeeded so far."""
    campaign = _campaign(session, campaign_id)
    method, rows = service.sensitivity(session, campaign)
    if _format(format, request, ("json", "csv")) == "csv":
        return PlainTextResponse(service.to_csv(rows), media_type="text/csv", headers={
            "Content-Disposition": f'attachment; filename="campaign-{campaign_id}-sensitivity.csv"'})
    counts = service.counts(session, campaign.id)
    return {"campaign_id": campaign_id, "method": method, "complete": campaign.finished_at is not None,
            "members_succeeded": counts["succeeded"], "items": rows}


@router.get("/{campaign_id}/capture", summary="Capture probability per group")
def capture(campaign_id: str, session: SessionDep):
    """Campaigns of runs with a target: per ``for_each`` group (one group without), ``members``, ``counted``
    (n: members that succeeded with a capture outcome), ``captured`` (k), ``probability`` k/n and its 95 %
    Wilson score ``interval`` (SPEC section 9), ``not_counted`` (failed, or no target). Computed from the
    members that succeeded so far."""
    campaign = _campaign(session, campaign_id)
    items = service.capture_probability(session, campaign)
    return {"campaign_id": campaign_id, "complete": campaign.finished_at is not None, "items": items}
