"""Submitting a scenario: check the limits, write the row (status ``queued``), then queue its id."""

from __future__ import annotations

import logging

from sqlalchemy import update
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.errors import Problem
from app.db.models import Simulation, Status, utcnow
from app.db.session import write_lock
from app.services import queue
from app.services.limits import check_work_limits, preflight
from sim import Scenario

log = logging.getLogger(__name__)


def simulation_row(scenario: Scenario, **extra) -> Simulation:
    """A new ``queued`` row with the filter columns copied from the scenario."""
    net, bullets = scenario.net, scenario.bullets
    return Simulation(
        status=Status.queued.value,
        progress=0.0,
        attempts=0,
        created_at=utcnow(),
        scenario=scenario.model_dump(mode="json"),
        engine=scenario.engine,
        material=net.material.name,
        knots_per_side=net.knots_per_side,
        mesh_length=net.mesh_length,
        net_side=(net.knots_per_side - 1) * net.mesh_length,
        cable_diameter=net.cable_diameter,
        bullet_mass=bullets.mass,
        speed=bullets.speed,
        shooting_angle=bullets.shooting_angle,
        t_end=scenario.numerics.t_end,
        node_steps=scenario.node_steps(),
        **extra,
    )


def submit(session: Session, settings: Settings, scenario: Scenario, team: str | None = None) -> Simulation:
    """Validate the work, store the row (owned by ``team``), queue it. A broker failure marks the row failed
    (so nothing is silently lost) and answers 503."""
    check_work_limits(scenario, settings)
    preflight(scenario)
    row = simulation_row(scenario, team=team)
    with write_lock(settings.resolved_database_url):
        session.add(row)
        session.commit()
    try:
        with write_lock(settings.resolved_broker_url.removeprefix("sqla+")):
            queue.send_run(settings, row.id)
    except Exception as error:  # noqa: BLE001 - turned into a failed row and a 503
        log.exception("could not queue simulation %s", row.id)
        session.execute(
            update(Simulation)
            .where(Simulation.id == row.id, Simulation.status == Status.queued.value)
            .values(
                status=Status.failed.value,
                finished_at=utcnow(),
                error=f"could not be queued: the broker is unreachable ({type(error).__name__})",
            )
        )
        session.commit()
        raise Problem(
            503,
            "Broker unreachable",
            f"the simulation {row.id} was stored but could not be queued; submit it again later",
            kind="broker-unreachable",
        ) from error
    return row


def cancel(session: Session, simulation_id: str) -> bool:
    """Mark a queued or running row cancelled; a running worker sees it at its next heartbeat and stops."""
    result = session.execute(
        update(Simulation)
        .where(
            Simulation.id == simulation_id,
            Simulation.status.in_([Status.queued.value, Status.running.value]),
        )
        .values(
            status=Status.cancelled.value,
            finished_at=utcnow(),
            lease_expires_at=None,
            error="cancelled by request",
        )
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return result.rowcount == 1
