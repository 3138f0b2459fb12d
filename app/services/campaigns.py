"""Campaigns in the service: submission (size limits, one ``simulations`` row per member, chunks queued),
progress counts, cancellation, and the results and sensitivity tables computed from SQL.

The design's expansion, the results-table layout and the sensitivity measures are the library's
(:mod:`sim.campaign`), so a campaign run here and one run with ``tethernet campaign`` locally give the
same tables.
"""

from __future__ import annotations

import io
import logging
import math
from collections.abc import Sequence
from datetime import datetime
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session, load_only

from app.core.config import Settings
from app.core.errors import Problem
from app.db.campaign_models import Campaign
from app.db.models import Simulation, Status, new_id, utcnow
from app.services import queue
from app.services.limits import check_work_limits
from app.services.submission import simulation_row
from sim.campaign.designs import (
    MAX_CAMPAIGN_MEMBERS,
    MAX_CAMPAIGN_NODE_STEPS,
    CampaignError,
    CampaignLimits,
    CampaignSpec,
)
from sim.campaign.results import OUTPUT_COLUMNS, scalar_outputs, table_columns
from sim.campaign.sensitivity import sensitivity_table
from worker import names

log = logging.getLogger(__name__)

MEMBER_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled")


def _setting(settings: Settings, name: str, default):
    return getattr(settings, name, default)


def limits_of(settings: Settings) -> CampaignLimits:
    return CampaignLimits(
        max_members=_setting(settings, "max_campaign_members", MAX_CAMPAIGN_MEMBERS),
        max_node_steps=_setting(settings, "max_campaign_node_steps", MAX_CAMPAIGN_NODE_STEPS),
    )


def chunk_size_for(members: int, settings: Settings) -> int:
    """Members per worker task: ``TETHERNET_CAMPAIGN_CHUNK_SIZE`` if set (> 0), else a sixteenth of the
    campaign, between 1 and 25. A chunk costs one broker round trip (up to a second of polling on the
    embedded SQLite broker) against 0.15-0.3 s per default member, so chunks should be several seconds of
    work; sixteen of them keep a few workers balanced to within one chunk at the end."""
    configured = _setting(settings, "campaign_chunk_size", 0)
    if configured:
        return int(configured)
    return max(1, min(25, math.ceil(members / 16)))


def _invalid(field: str, message: str, member: int | None = None, kind: str = "invalid-input",
             title: str = "Invalid input") -> Problem:
    item: dict[str, Any] = {"field": field, "message": message, "type": kind.replace("-", "_")}
    if member is not None:
        item["member"] = member
    detail = f"{field}: {message}" if member is None else f"{field} (member {member}): {message}"
    return Problem(422, title, detail, kind=kind, field=field, errors=[item])


def submit_campaign(session: Session, settings: Settings, spec: CampaignSpec) -> Campaign:
    """Check the campaign's size and every member, store the campaign and its members (``queued``), then
    queue the members in chunks. Nothing is stored or queued unless every check passes."""
    limits = limits_of(settings)
    try:
        spec.check_count(limits)  # before expanding anything
        members = spec.expand(limits)
    except CampaignError as error:
        title = "Beyond the work limits" if "limit" in error.message else "Invalid input"
        kind = "work-limit" if "limit" in error.message else "invalid-input"
        raise _invalid(error.field, error.message, error.member, kind=kind, title=title) from error
    checked: set[str] = set()
    for member in members:
        # The service's per-run limits depend on the net, the numerics and the knot masses, not on how
        # the bullets are shot: check each distinct configuration once (each check builds the net).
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

    chunk_size = chunk_size_for(len(members), settings)
    campaign = Campaign(
        id=new_id(),
        name=spec.name,
        description=spec.description,
        kind=spec.design.kind,
        status="queued",
        spec=spec.model_dump(mode="json"),
        varied_paths=spec.varied_paths(),
        member_count=len(members),
        chunk_size=chunk_size,
        node_steps=sum(m.node_steps for m in members),
        created_at=utcnow(),
    )
    session.add(campaign)
    ids = []
    for member in members:
        row = simulation_row(
            member.scenario,
            id=new_id(),
            campaign_id=campaign.id,
            campaign_member=member.index,
            campaign_sweep=member.sweep,
            campaign_inputs=member.inputs,
        )
        ids.append(row.id)
        session.add(row)
    session.commit()

    chunks = [ids[start : start + chunk_size] for start in range(0, len(ids), chunk_size)]
    for number, chunk in enumerate(chunks):
        try:
            send_chunk(settings, campaign.id, chunk)
        except Exception as error:  # noqa: BLE001 - the unsent members are failed, the answer is 503
            log.exception("could not queue chunk %d of campaign %s", number, campaign.id)
            unsent = [i for c in chunks[number:] for i in c]
            _fail_unsent(session, unsent, error)
            refresh_status(session, campaign)
            raise Problem(
                503,
                "Broker unreachable",
                f"campaign {campaign.id} was stored but {len(unsent)} of its {len(ids)} members could not be "
                "queued (marked failed); submit the campaign again later",
                kind="broker-unreachable",
            ) from error
    return campaign


def _work_signature(scenario) -> str:
    import json

    data = scenario.model_dump(mode="json")
    data["bullets"].pop("speed", None)
    data["bullets"].pop("shooting_angle", None)
    return json.dumps(data, sort_keys=True)


def send_chunk(settings: Settings, campaign_id: str, simulation_ids: Sequence[str]) -> None:
    """Queue one chunk task: the members run one after the other in one worker process. The task's hard
    time limit scales with the chunk (each member still has the per-run soft limit)."""
    queue.client(settings).send_task(
        names.RUN_CAMPAIGN_CHUNK,
        args=[campaign_id, list(simulation_ids)],
        queue=settings.queue,
        time_limit=settings.task_time_limit * len(simulation_ids),
        soft_time_limit=settings.task_soft_time_limit * len(simulation_ids),
        retry=True,
        retry_policy={"max_retries": 2, "interval_start": 0.2, "interval_step": 0.5, "interval_max": 1.0},
    )


def _fail_unsent(session: Session, ids: Sequence[str], error: Exception) -> None:
    for start in range(0, len(ids), 500):
        session.execute(
            update(Simulation)
            .where(Simulation.id.in_(ids[start : start + 500]), Simulation.status == Status.queued.value)
            .values(
                status=Status.failed.value,
                finished_at=utcnow(),
                error=f"could not be queued: the broker is unreachable ({type(error).__name__})",
            )
            .execution_options(synchronize_session=False)
        )
    session.commit()


# ------------------------------------------------------------------------------------------------- status


def counts(session: Session, campaign_id: str) -> dict[str, int]:
    """Members per status (every status present, zeros included)."""
    rows = session.execute(
        select(Simulation.status, func.count())
        .where(Simulation.campaign_id == campaign_id)
        .group_by(Simulation.status)
    ).all()
    out = {name: 0 for name in MEMBER_STATUSES}
    for status, count in rows:
        out[status] = int(count)
    return out


def timing(session: Session, campaign_id: str) -> dict[str, datetime | None]:
    first, last = session.execute(
        select(func.min(Simulation.started_at), func.max(Simulation.finished_at)).where(
            Simulation.campaign_id == campaign_id
        )
    ).one()
    return {"started_at": _utc(first), "last_finished_at": _utc(last)}


def _utc(value):
    from datetime import UTC

    if value is not None and value.tzinfo is None:
        value = value.replace(tzinfo=UTC)
    return value


def status_from(counts_: dict[str, int], cancelled: bool) -> str:
    total = sum(counts_.values())
    active = counts_["queued"] + counts_["running"]
    if cancelled:
        return "cancelled"
    if active == 0 and total > 0:
        if counts_["failed"] == 0 and counts_["cancelled"] == 0:
            return "succeeded"
        if counts_["succeeded"] == 0:
            return "failed"
        return "completed"
    if counts_["queued"] == total:
        return "queued"
    return "running"


def refresh_status(session: Session, campaign: Campaign) -> dict[str, int]:
    """Recompute the campaign's status from its members and store it; returns the counts."""
    counts_ = counts(session, campaign.id)
    status = status_from(counts_, campaign.cancelled_at is not None)
    values: dict[str, Any] = {}
    if status != campaign.status:
        values["status"] = status
    if counts_["queued"] + counts_["running"] == 0 and campaign.finished_at is None:
        values["finished_at"] = timing(session, campaign.id)["last_finished_at"] or utcnow()
    if values:
        session.execute(
            update(Campaign).where(Campaign.id == campaign.id).values(**values)
            .execution_options(synchronize_session=False)
        )
        session.commit()
        for key, value in values.items():
            setattr(campaign, key, value)
    return counts_


def refresh_status_by_id(session: Session, campaign_id: str) -> None:
    campaign = session.get(Campaign, campaign_id)
    if campaign is not None and campaign.finished_at is None:
        refresh_status(session, campaign)


def cancel_campaign(session: Session, campaign: Campaign) -> int:
    """Cancel the members that have not started (running ones finish); returns how many were cancelled."""
    now = utcnow()
    result = session.execute(
        update(Simulation)
        .where(Simulation.campaign_id == campaign.id, Simulation.status == Status.queued.value)
        .values(status=Status.cancelled.value, finished_at=now, lease_expires_at=None,
                error="cancelled with its campaign")
        .execution_options(synchronize_session=False)
    )
    if campaign.cancelled_at is None:
        session.execute(
            update(Campaign).where(Campaign.id == campaign.id).values(cancelled_at=now, status="cancelled")
            .execution_options(synchronize_session=False)
        )
        campaign.cancelled_at, campaign.status = now, "cancelled"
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
    """One row per member, in member order: ``member``, ``status``, ``sweep``, the varied inputs by dotted
    path, every scalar output (see :mod:`sim.campaign.results`), ``error``, ``wall_time`` [s] and
    ``simulation_id``."""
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
        inputs = sim_row.campaign_inputs or {}
        outputs = scalar_outputs(sim_row.metrics) if sim_row.metrics else {}
        row: dict[str, Any] = {
            "member": sim_row.campaign_member,
            "status": sim_row.status,
            "sweep": sim_row.campaign_sweep,
        }
        for path in paths:
            row[path] = inputs.get(path)
        for column in OUTPUT_COLUMNS:
            row[column] = outputs.get(column)
        error = sim_row.error
        if error and sim_row.error_field:
            error = f"{sim_row.error_field}: {error}"
        row["error"] = error
        row["wall_time"] = sim_row.wall_time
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


def to_csv(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    import csv

    if columns is None:
        columns = []
        for row in rows:
            columns.extend(k for k in row if k not in columns)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return buffer.getvalue()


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
