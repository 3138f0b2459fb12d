"""Removing stored work for good: a finished simulation with its outputs, or a finished campaign with its
members and their outputs (``DELETE ...?purge=true``). ``DELETE`` without ``purge`` cancels."""

from __future__ import annotations

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from app.core.errors import Problem
from app.db.models import Campaign, Simulation, SimulationOutput
from app.db.statuses import SIMULATION_FINISHED, SimulationStatus

ACTIVE = (SimulationStatus.queued.value, SimulationStatus.running.value)


def purge_simulation(session: Session, row: Simulation) -> None:
    if row.status not in {s.value for s in SIMULATION_FINISHED}:
        raise Problem(409, "Not finished", f"simulation {row.id} is {row.status}; cancel it first "
                      f"(DELETE /v1/simulations/{row.id}), then purge it", kind="not-finished")
    if row.campaign_id is not None:
        raise Problem(409, "Campaign member", f"simulation {row.id} is a member of campaign {row.campaign_id}; "
                      f"purge the campaign (DELETE /v1/campaigns/{row.campaign_id}?purge=true)",
                      kind="campaign-member")
    session.execute(delete(SimulationOutput).where(SimulationOutput.simulation_id == row.id))
    session.execute(delete(Simulation).where(Simulation.id == row.id))
    session.commit()


def purge_campaign(session: Session, campaign: Campaign) -> int:
    """Remove the campaign, its members and their outputs; returns the number of members removed."""
    active = session.execute(
        select(func.count()).where(Simulation.campaign_id == campaign.id, Simulation.status.in_(ACTIVE))
    ).scalar_one()
    if active:
        raise Problem(409, "Not finished", f"campaign {campaign.id} has {active} member(s) queued or running; "
                      f"cancel it first (DELETE /v1/campaigns/{campaign.id}) and wait for them", kind="not-finished")
    members = select(Simulation.id).where(Simulation.campaign_id == campaign.id).scalar_subquery()
    session.execute(delete(SimulationOutput).where(SimulationOutput.simulation_id.in_(members)))
    removed = session.execute(delete(Simulation).where(Simulation.campaign_id == campaign.id)).rowcount
    session.execute(delete(Campaign).where(Campaign.id == campaign.id))
    session.commit()
    return int(removed or 0)
