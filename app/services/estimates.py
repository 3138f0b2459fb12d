"""Work estimates before anything is submitted: for a scenario and for a campaign, the members, the work
(mass-spring node-step equivalents), the estimated core-seconds (the engines' own estimates, see
:class:`sim.engines.WorkEstimate`) and whether this service would accept it, with the same problems
(field, message) that submitting it would answer. The dashboard shows these instead of computing its own."""

from __future__ import annotations

import math
from typing import Any

from app.core.config import Settings
from app.core.errors import Problem
from app.services.campaigns import checked_members, limits_of
from app.services.limits import check_narrowed_inputs, check_work_limits, preflight
from sim import Scenario
from sim.campaign.designs import CampaignError, CampaignLimits, CampaignSpec


def service_limits(settings: Settings) -> dict[str, float]:
    return {
        "max_run_core_seconds": settings.max_run_core_seconds,
        "max_campaign_members": settings.max_campaign_members,
        "max_campaign_node_steps": settings.max_campaign_node_steps,
    }


def _problems(problem: Problem) -> list[dict[str, Any]]:
    return list(problem.errors or [{"field": problem.field, "message": problem.detail, "type": problem.kind}])


def estimate_simulation(settings: Settings, scenario: Scenario) -> dict[str, Any]:
    """The estimate of one run (what ``POST /v1/simulations`` would check). An input above the bound this service
    narrows it to is a 422, as on submission: the OpenAPI document gives that bound as the input's maximum, so
    the request is invalid, not an estimate beyond the work limits (which answers 200 with its problems)."""
    check_narrowed_inputs(scenario, settings)
    work = scenario.work()
    problems: list[dict[str, Any]] = []
    try:
        check_work_limits(scenario, settings)
        preflight(scenario)
    except Problem as problem:
        problems = _problems(problem)
    return {
        "kind": "simulation",
        "members": 1,
        "engines": {scenario.engine: 1},
        "node_steps": work.node_steps,
        "core_seconds": work.core_seconds,
        "time_step": work.time_step,
        "contact_time_step": work.contact_time_step,
        "within_limits": not problems,
        "problems": problems,
        "limits": service_limits(settings),
    }


def estimate_campaign(settings: Settings, spec: CampaignSpec) -> dict[str, Any]:
    """The estimate of a campaign (what ``POST /v1/campaigns`` would check): members as the design expands
    them (``for_each`` included), their total work and core-seconds (each member run alone up to its
    ``numerics.t_end``: an upper bound, members in SIMD lanes cost less), and the limit problems."""
    check_narrowed_inputs(spec.base, settings, prefix="base.")  # the base's bounds, as a scenario's (above)
    problems: list[dict[str, Any]] = []
    members = None
    try:
        members = checked_members(settings, spec)
    except Problem as problem:
        problems = _problems(problem)
    count = spec.member_count()
    if members is None and count <= limits_of(settings).max_members:
        try:  # the work of a campaign beyond the work limits is still worth showing
            members = spec.expand(CampaignLimits(max_members=count, max_node_steps=math.inf))
        except CampaignError:
            members = None  # an invalid member: named in the problems
    estimates = [m.scenario.work() for m in members] if members is not None else None
    engines: dict[str, int] = {}
    for member in members or []:
        engines[member.scenario.engine] = engines.get(member.scenario.engine, 0) + 1
    return {
        "kind": "campaign",
        "members": count,
        "engines": engines,
        "node_steps": sum(e.node_steps for e in estimates) if estimates is not None else None,
        "core_seconds": sum(e.core_seconds for e in estimates) if estimates is not None else None,
        "time_step": None,
        "contact_time_step": None,
        "within_limits": not problems,
        "problems": problems,
        "limits": service_limits(settings),
    }
