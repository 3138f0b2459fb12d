"""``/v1/estimates``: how much work a scenario or a campaign is, and whether this service accepts it, before
submitting it (nothing is stored or queued)."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from pydantic import BaseModel, Field

from app.api.auth import AUTH_RESPONSES, CallerDep
from app.api.deps import SessionDep, SettingsDep
from app.api.routes.campaigns import _CampaignRoute
from app.services import estimates
from sim import Scenario
from sim.campaign.designs import CampaignSpec

router = APIRouter(prefix="/estimates", tags=["estimates"], responses=AUTH_RESPONSES)
campaign_router = APIRouter(route_class=_CampaignRoute)  # design errors named as on POST /v1/campaigns


class Estimate(BaseModel):
    kind: Literal["simulation", "campaign"]
    members: int = Field(..., description="Runs it makes (a campaign's design expanded, for_each included) [-]")
    engines: dict[str, int] = Field(..., description="Members per engine [-]")
    node_steps: float | None = Field(
        ..., description="Work: mass-spring node-step equivalents up to numerics.t_end, summed over members [-]; "
        "null if the members cannot be expanded"
    )
    core_seconds: float | None = Field(
        ..., description="Estimated wall time on one core, each member run alone up to numerics.t_end, summed "
        "[s]; an upper bound (early stops and SIMD lanes take less); null if the members cannot be expanded"
    )
    time_step: float | None = Field(..., description="Integration step the engine will take (a simulation) [s]")
    contact_time_step: float | None = Field(
        None, description="The finer step taken where the net is near the target (a simulation with a target) [s]"
    )
    within_limits: bool = Field(..., description="Whether submitting it would be accepted")
    problems: list[dict[str, Any]] = Field(
        ..., description="Why not: what the submission would answer (field, message, type, member)"
    )
    limits: dict[str, float] = Field(..., description="This service's work limits")


@router.post("/simulation", response_model=Estimate, operation_id="estimates-simulation",
             summary="Estimate a scenario's work")
def estimate_simulation(scenario: Scenario, settings: SettingsDep, session: SessionDep, caller: CallerDep):
    """The work of a run of ``scenario`` (the body of ``POST /v1/simulations``) and whether it is within
    this service's limits. An invalid scenario is a 422 naming the field, as on submission."""
    _admit(session, caller)
    return estimates.estimate_simulation(settings, scenario)


@campaign_router.post("/campaign", response_model=Estimate, operation_id="estimates-campaign",
                      summary="Estimate a campaign's work")
def estimate_campaign(spec: CampaignSpec, settings: SettingsDep, session: SessionDep, caller: CallerDep):
    """Members, total work and core-seconds of a campaign (the body of ``POST /v1/campaigns``) and whether
    it is within this service's limits. A malformed campaign is a 422 naming the field, as on submission."""
    _admit(session, caller)
    return estimates.estimate_campaign(settings, spec)


def _admit(session: SessionDep, caller: CallerDep) -> None:
    """Refuse an unknown or revoked key (401), as the routes of the work do; the key is the only read, so the
    session is closed before the estimate's computation instead of holding its connection through it."""
    caller.access_in(session)
    session.close()


router.include_router(campaign_router)
