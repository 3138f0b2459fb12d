"""A campaign's status from its members' rows: counts per status, timing, and the stored ``status`` kept
up to date. The database layer, so that both the API (when a campaign is read) and the workers (after each
chunk) use it without the worker reaching into the API's services."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.db.models import Campaign, Simulation, utcnow
from app.db.statuses import CampaignStatus, SimulationStatus

MEMBER_STATUSES = tuple(status.value for status in SimulationStatus)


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
    if value is not None and value.tzinfo is None:
        value = value.replace(tzinfo=UTC)
    return value


def status_from(counts_: dict[str, int], cancelled: bool) -> str:
    """The campaign's status (a ``CampaignStatus`` value) from its members' counts."""
    total = sum(counts_.values())
    active = counts_[SimulationStatus.queued.value] + counts_[SimulationStatus.running.value]
    if cancelled:
        return CampaignStatus.cancelled.value
    if active == 0 and total > 0:
        if counts_[SimulationStatus.failed.value] == 0 and counts_[SimulationStatus.cancelled.value] == 0:
            return CampaignStatus.succeeded.value
        if counts_[SimulationStatus.succeeded.value] == 0:
            return CampaignStatus.failed.value
        return CampaignStatus.completed.value
    if counts_[SimulationStatus.queued.value] == total:
        return CampaignStatus.queued.value
    return CampaignStatus.running.value


def refresh_status(session: Session, campaign: Campaign) -> dict[str, int]:
    """Recompute the campaign's status from its members and store it; returns the counts."""
    counts_ = counts(session, campaign.id)
    status = status_from(counts_, campaign.cancelled_at is not None)
    values: dict[str, Any] = {}
    if status != campaign.status:
        values["status"] = status
    active = counts_[SimulationStatus.queued.value] + counts_[SimulationStatus.running.value]
    if active == 0 and campaign.finished_at is None:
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
