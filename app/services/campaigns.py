"""Campaigns in the service: submission (size limits, one ``simulations`` row per member, chunks queued),
progress counts, cancellation, and the results and sensitivity tables computed from SQL.

The design's expansion, the results-table layout and the sensitivity measures are the library's
(:mod:`sim.campaign`), so a campaign run here and one run with ``tethernet campaign`` locally give the
same tables.
"""

from __future__ import annotations

import io
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import insert, select, update
from sqlalchemy.orm import Session, load_only

from app.core import broker
from app.core.config import Settings
from app.core.errors import Problem
from app.core.tasks import RUN_CAMPAIGN_CHUNK
from app.db.campaign_status import MEMBER_STATUSES, counts, refresh_status, status_from, timing  # noqa: F401
from app.db.models import Campaign, Simulation, new_id, utcnow
from app.db.statuses import CampaignStatus, SimulationStatus
from app.services import idempotency, queue
from app.services.limits import check_work_limits, explain_bounds
from app.services.submission import simulation_values
from sim.campaign.designs import (
    MAX_CAMPAIGN_MEMBERS,
    MAX_CAMPAIGN_NODE_STEPS,
    CampaignError,
    CampaignLimits,
    CampaignSpec,
    Member,
)
from sim.campaign.execution import chunk_size
from sim.campaign.results import results_row, scalar_outputs, table_columns, to_csv  # noqa: F401 (to_csv: routes)
from sim.campaign.sensitivity import sensitivity_table

log = logging.getLogger(__name__)

def _setting(settings: Settings, name: str, default):
    return getattr(settings, name, default)


def limits_of(settings: Settings) -> CampaignLimits:
    return CampaignLimits(
        max_members=_setting(settings, "max_campaign_members", MAX_CAMPAIGN_MEMBERS),
        max_node_steps=_setting(settings, "max_campaign_node_steps", MAX_CAMPAIGN_NODE_STEPS),
    )


def chunk_size_for(members: int, settings: Settings) -> int:
    """Members per worker task: ``TETHERNET_CAMPAIGN_CHUNK_SIZE`` if set (> 0), else the campaign execution
    path's rule (:func:`sim.campaign.execution.chunk_size`) for ``TETHERNET_WORKER_CONCURRENCY`` processes."""
    configured = _setting(settings, "campaign_chunk_size", 0)
    if configured:
        return int(configured)
    return chunk_size(members, settings.worker_concurrency)


def _invalid(field: str, message: str, member: int | None = None, kind: str = "invalid-input",
             title: str = "Invalid input") -> Problem:
    item: dict[str, Any] = {"field": field, "message": message, "type": kind.replace("-", "_")}
    if member is not None:
        item["member"] = member
    detail = f"{field}: {message}" if member is None else f"{field} (member {member}): {message}"
    return Problem(422, title, detail, kind=kind, field=field, errors=[item])


SHOT_PATHS = {"bullets.speed", "bullets.shooting_angle"}
"""Inputs that change neither a member's work nor its output size when it has no target (see ``_work_signature``).
With a target they do: how fast the net closes on it sets when the contact's finer step starts (the capture
study's base: 2.28e7 node-steps at 10 m/s, 2.84e7 at 28 m/s)."""


def check_total_before_expanding(spec: CampaignSpec, settings: Settings, limits: CampaignLimits) -> None:
    """When the design varies only how the bullets are shot, every member has the base's work and output:
    check the base's per-run limits once and the campaign's total work, before any member is validated
    (validating thousands of members costs seconds of API time)."""
    if spec.base.target is not None or not set(spec.varied_paths()) <= SHOT_PATHS:
        return
    try:
        check_work_limits(spec.base, settings)
    except Problem as problem:
        field = f"base.{problem.field}" if problem.field else "base"
        raise _invalid(field, problem.detail.split(": ", 1)[-1], kind="work-limit", title=problem.title) from problem
    work = spec.member_count() * spec.base.node_steps()
    if work > limits.max_node_steps:
        raise _invalid(
            "design",
            f"the campaign needs {work:.3g} node-steps in total (sum over members of nodes x t_end / time_step), "
            f"above the limit of {limits.max_node_steps:.3g}; reduce the member count, base.numerics.t_end or "
            "the net size",
            kind="work-limit",
            title="Beyond the work limits",
        )


def checked_members(settings: Settings, spec: CampaignSpec) -> list[Member]:
    """The campaign's members, expanded and validated, once its size (members, then total work) and every
    member's run are within this service's limits; a 422 :class:`Problem` naming the field otherwise. What
    submission checks, and what the work estimate (:mod:`app.services.estimates`) reports."""
    limits = limits_of(settings)
    try:
        spec.check_count(limits)  # before expanding anything
        check_total_before_expanding(spec, settings, limits)
        members = spec.expand(limits)
    except CampaignError as error:
        message = error.message
        if error.cause is not None:  # a bound this service narrows is told as this service's range
            explained = explain_bounds([error.cause], settings)[0]
            if explained["message"] != error.cause["message"]:
                message = f"{error.cause['field']}: {explained['message']}"
        title = "Beyond the work limits" if "limit" in message else "Invalid input"
        kind = "work-limit" if "limit" in message else "invalid-input"
        raise _invalid(error.field, message, error.member, kind=kind, title=title) from error
    checked: set[str] = set()
    for member in members:
        # The service's per-run limits depend on the net, the numerics and the knot masses, and on how the
        # bullets are shot only with a target (SHOT_PATHS): check each distinct configuration once (each check
        # builds the net).
        key = _work_signature(member.scenario)
        if key in checked:
            continue
        checked.add(key)
        try:
            check_work_limits(member.scenario, settings)
        except Problem as problem:
            path = problem.field or "base"
            field = spec.source_field(path, member) if path != "base" else "base"
            message = problem.detail.split(": ", 1)[-1]
            raise _invalid(field, message, member.index, kind="work-limit", title=problem.title) from problem
    return members


@dataclass(frozen=True)
class SubmittedCampaign:
    """The answer to a campaign's submission: the first one's again (``replayed``) for a repeated key."""

    id: str
    status: str
    members: int
    replayed: bool = False

    @classmethod
    def first_answer(cls, response: dict) -> SubmittedCampaign:
        # Answers remembered before the status was (a campaign is always queued when first answered).
        return cls(id=response["id"], status=response.get("status", CampaignStatus.queued.value),
                   members=response["members"], replayed=True)


def submit_campaign(session: Session, settings: Settings, spec: CampaignSpec,
                    idempotency_key: str | None = None, team: str | None = None) -> SubmittedCampaign:
    """Check the campaign's size and every member, store the campaign and its members (``queued``, owned by
    ``team``), then queue the members in chunks. Nothing is stored or queued unless every check passes. With
    ``idempotency_key``, a repeated request of the same team gets the first one's answer again, also once that
    campaign is purged (as a repeated run's submission does)."""
    scope = idempotency.scope_of("campaigns", team)
    request_hash = None
    if idempotency_key is not None:
        idempotency.check_key(idempotency_key)
        request_hash = idempotency.digest(spec)
        prior = idempotency.replay(session, scope, idempotency_key, request_hash)
        if prior is not None:
            return SubmittedCampaign.first_answer(prior.response)
    members = checked_members(settings, spec)
    chunk_size = chunk_size_for(len(members), settings)
    campaign = Campaign(
        id=new_id(),
        name=spec.name,
        description=spec.description,
        kind=spec.design.kind,
        status=CampaignStatus.queued.value,
        spec=spec.model_dump(mode="json"),
        varied_paths=spec.varied_paths(),
        member_count=len(members),
        chunk_size=chunk_size,
        node_steps=sum(m.node_steps for m in members),
        created_at=utcnow(),
        team=team,
    )
    session.add(campaign)
    if idempotency_key is not None:
        idempotency.remember(session, scope, idempotency_key, request_hash, 202,
                             {"id": campaign.id, "status": campaign.status, "members": len(members)})
    now = utcnow()
    rows = [
        simulation_values(
            member.scenario,
            id=new_id(),
            sent_at=now,
            send_count=1,
            campaign_id=campaign.id,
            campaign_member=member.index,
            campaign_sweep=member.sweep,
            campaign_inputs=member.inputs,
            team=team,
        )
        for member in members
    ]
    ids = [row["id"] for row in rows]
    # One bulk INSERT (the campaign's row is flushed before it) instead of an ORM object added per member: the
    # submission of 10,000 Monte Carlo members on SQLite, in process, 5.1 / 7.8 / 6.9 -> 4.6 / 6.2 / 4.6 s of CPU
    # (three rounds alternating, a busy machine; twenty-fifth session).
    session.execute(insert(Simulation), rows)
    prior = idempotency.commit_or_replay(session, scope, idempotency_key, request_hash)
    if prior is not None:
        return SubmittedCampaign.first_answer(prior.response)

    chunks = [ids[start : start + chunk_size] for start in range(0, len(ids), chunk_size)]
    for number, chunk in enumerate(chunks):
        try:
            send_chunk(settings, campaign.id, chunk)
        except Exception as error:  # noqa: BLE001 - the unsent members are failed, the answer is 503
            log.exception("could not queue chunk %d of campaign %s", number, campaign.id)
            unsent = [i for c in chunks[number:] for i in c]
            _fail_unsent(session, unsent, error)
            refresh_status(session, campaign)
            if idempotency_key is not None:
                idempotency.forget(session, scope, idempotency_key)
            raise Problem(
                503,
                "Broker unreachable",
                f"campaign {campaign.id} was stored but {len(unsent)} of its {len(ids)} members could not be "
                "queued (marked failed); submit the campaign again later",
                kind="broker-unreachable",
            ) from error
    return SubmittedCampaign(id=campaign.id, status=campaign.status, members=campaign.member_count)


def _work_signature(scenario) -> str:
    import json

    data = scenario.model_dump(mode="json")
    if scenario.target is None:
        for path in SHOT_PATHS:
            data["bullets"].pop(path.split(".", 1)[1], None)
    return json.dumps(data, sort_keys=True)


def send_chunk(settings: Settings, campaign_id: str, simulation_ids: Sequence[str]) -> None:
    """Queue one chunk task: the members run one after the other in one worker process. The task's hard
    time limit scales with the chunk (each member still has the per-run soft limit)."""
    queue.client(settings).send_task(
        RUN_CAMPAIGN_CHUNK,
        args=[campaign_id, list(simulation_ids)],
        queue=settings.queue,
        time_limit=settings.task_time_limit * len(simulation_ids),
        soft_time_limit=settings.task_soft_time_limit * len(simulation_ids),
        retry=True,
        retry_policy=broker.publish_retry_policy(settings),
    )


def _fail_unsent(session: Session, ids: Sequence[str], error: Exception) -> None:
    for start in range(0, len(ids), 500):
        session.execute(
            update(Simulation)
            .where(Simulation.id.in_(ids[start : start + 500]), Simulation.status == SimulationStatus.queued.value)
            .values(
                status=SimulationStatus.failed.value,
                finished_at=utcnow(),
                error=f"could not be queued: the broker is unreachable ({type(error).__name__})",
            )
            .execution_options(synchronize_session=False)
        )
    session.commit()


# ------------------------------------------------------------------------------------------------- status


def cancel_campaign(session: Session, campaign: Campaign) -> int:
    """Cancel the members that have not started (running ones finish); returns how many were cancelled."""
    now = utcnow()
    result = session.execute(
        update(Simulation)
        .where(Simulation.campaign_id == campaign.id, Simulation.status == SimulationStatus.queued.value)
        .values(status=SimulationStatus.cancelled.value, finished_at=now, lease_expires_at=None,
                error="cancelled with its campaign")
        .execution_options(synchronize_session=False)
    )
    if campaign.cancelled_at is None:
        session.execute(
            update(Campaign)
            .where(Campaign.id == campaign.id)
            .values(cancelled_at=now, status=CampaignStatus.cancelled.value)
            .execution_options(synchronize_session=False)
        )
        campaign.cancelled_at, campaign.status = now, CampaignStatus.cancelled.value
    session.commit()
    return int(result.rowcount or 0)


# ------------------------------------------------------------------------------------------------ results


ROW_COLUMNS = (
    "id", "status", "campaign_member", "campaign_sweep", "campaign_inputs", "metrics", "error", "error_field",
    "wall_time",
)


def results_rows(
    session: Session, campaign: Campaign, status: str | None = None, limit: int | None = None, offset: int = 0
) -> list[dict[str, Any]]:
    """One row per member, in member order, as :func:`sim.campaign.results.results_row` lays it out (the
    local runner's layout), plus ``simulation_id``."""
    statement = (
        select(Simulation)
        .options(load_only(*(getattr(Simulation, c) for c in ROW_COLUMNS)))
        .where(Simulation.campaign_id == campaign.id)
        .order_by(Simulation.campaign_member)
    )
    if status is not None:
        statement = statement.where(Simulation.status == status)
    if limit is not None:
        statement = statement.limit(limit).offset(offset)
    rows = []
    paths = list(campaign.varied_paths)
    for sim_row in session.execute(statement).scalars():
        error = sim_row.error
        if error and sim_row.error_field:
            error = f"{sim_row.error_field}: {error}"
        outcome = {
            "status": sim_row.status,
            "outputs": scalar_outputs(sim_row.metrics) if sim_row.metrics else {},
            "error": error,
            "wall_time": sim_row.wall_time,
        }
        row = results_row(sim_row.campaign_member, sim_row.campaign_sweep, sim_row.campaign_inputs or {}, outcome,
                          paths)
        row["simulation_id"] = sim_row.id
        rows.append(row)
    return rows


def result_columns(campaign: Campaign) -> list[str]:
    return [*table_columns(campaign.varied_paths), "simulation_id"]


def spec_of(campaign: Campaign) -> CampaignSpec:
    return CampaignSpec.model_validate(campaign.spec)


def sensitivity(session: Session, campaign: Campaign) -> tuple[str, list[dict[str, Any]]]:
    """``(method, rows)``: the SPEC section 8 dependency for one-at-a-time designs, standardised regression
    coefficients and Spearman rank correlations otherwise."""
    spec = spec_of(campaign)
    method = "dependency" if spec.design.kind == "one_at_a_time" else "src_spearman"
    return method, sensitivity_table(spec, results_rows(session, campaign))


def to_parquet(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {column: [row.get(column) for row in rows] for column in columns}
    arrays = {}
    for column, values in data.items():
        try:
            arrays[column] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types (e.g. numbers and names): as text
            arrays[column] = pa.array([None if v is None else str(v) for v in values], type=pa.string())
    table = pa.table(arrays)
    sink = io.BytesIO()
    pq.write_table(table, sink)
    return sink.getvalue()


def capture_probability(session: Session, campaign: Campaign) -> list[dict[str, Any]]:
    """Capture probability per ``for_each`` group with its 95 % Wilson interval (sim.campaign.capture), from
    the members that succeeded so far."""
    from sim.campaign.capture import capture_summary

    members = spec_of(campaign).expand(validate=False)
    return capture_summary(members, results_rows(session, campaign))
