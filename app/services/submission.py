"""Submitting a scenario: check the limits, write the row (status ``queued``, its send recorded) and the
``Idempotency-Key``'s answer in one transaction, then queue its id. Should the API die between the
commit and the send, the workers' reconciler (worker.sweeper) sends it after ``TETHERNET_RESEND_DELAY``:
the row is the outbox."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

from sqlalchemy import insert, update
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.errors import Problem
from app.db.models import Simulation, new_id, utcnow
from app.db.session import single_statements, write_lock
from app.db.statuses import SimulationStatus
from app.services import idempotency, queue
from app.services.limits import check_work_limits, preflight
from sim import Scenario

log = logging.getLogger(__name__)


def simulation_row(scenario: Scenario, **extra) -> Simulation:
    """A new ``queued`` row with the filter columns copied from the scenario."""
    return Simulation(**simulation_values(scenario, **extra))


def simulation_values(scenario: Scenario, **extra) -> dict:
    """The column values of a new ``queued`` row of ``scenario`` (the columns left out are NULL)."""
    net, bullets = scenario.net, scenario.bullets
    return dict(
        status=SimulationStatus.queued.value,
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


@dataclass(frozen=True)
class Submitted:
    id: str
    status: str
    location: str
    replayed: bool = False

    def body(self) -> dict:
        return {"id": self.id, "status": self.status, "location": self.location}


SCOPE = "simulations"
_INSERT = insert(Simulation.__table__)
"""A Core insert of the columns given, its values passed as parameters (compiled once per set of columns).
The ORM's names every column of the table (NULL for the others), and past 50 parameters psycopg parses the
statement anew on every execution instead of caching it; ``insert(...).values(...)`` builds and hashes a
new statement each time. Together about 1 ms of a submission's CPU (bench/api_load.py)."""


def submit(session: Session, settings: Settings, scenario: Scenario, idempotency_key: str | None = None,
           owner: Callable[[Session], str | None] | None = None) -> Submitted:
    """Validate the work, store the row (owned by the team ``owner(session)`` gives, none without it: the
    caller's API key is looked up there, on this session, before anything else), queue it. A broker failure
    marks the row failed (so nothing is silently lost) and answers 503. With ``idempotency_key``, a repeated
    request of the same team returns the first answer."""
    if idempotency_key is None:
        single_statements(session)  # the insert and the owner's look-up are the whole of it
    team = owner(session) if owner is not None else None
    scope = idempotency.scope_of(SCOPE, team)
    request_hash = None
    if idempotency_key is not None:
        idempotency.check_key(idempotency_key)
        request_hash = idempotency.digest(scenario)
        prior = idempotency.replay(session, scope, idempotency_key, request_hash)
        if prior is not None:
            return Submitted(**prior.response, replayed=True)
    check_work_limits(scenario, settings)
    preflight(scenario)
    values = simulation_values(scenario, id=new_id(), sent_at=utcnow(), send_count=1, team=team)
    row_id = values["id"]
    answer = Submitted(row_id, SimulationStatus.queued.value, f"/v1/simulations/{row_id}")
    with write_lock(settings.resolved_database_url):
        session.execute(_INSERT, values)
        if idempotency_key is not None:
            idempotency.remember(session, scope, idempotency_key, request_hash, 202, answer.body())
        prior = idempotency.commit_or_replay(session, scope, idempotency_key, request_hash)
        if prior is not None:
            return Submitted(**prior.response, replayed=True)
    try:
        with write_lock(settings.resolved_broker_url.removeprefix("sqla+")):
            queue.send_run(settings, row_id)
    except Exception as error:  # noqa: BLE001 - turned into a failed row and a 503
        log.exception("could not queue simulation %s", row_id)
        session.execute(
            update(Simulation)
            .where(Simulation.id == row_id, Simulation.status == SimulationStatus.queued.value)
            .values(
                status=SimulationStatus.failed.value,
                finished_at=utcnow(),
                error=f"could not be queued: the broker is unreachable ({type(error).__name__})",
            )
        )
        session.commit()
        if idempotency_key is not None:
            idempotency.forget(session, scope, idempotency_key)
        raise Problem(
            503,
            "Broker unreachable",
            f"the simulation {row_id} was stored but could not be queued; submit it again later",
            kind="broker-unreachable",
        ) from error
    return answer


def cancel(session: Session, simulation_id: str) -> bool:
    """Mark a queued or running row cancelled; a running worker sees it at its next heartbeat and stops."""
    result = session.execute(
        update(Simulation)
        .where(
            Simulation.id == simulation_id,
            Simulation.status.in_([SimulationStatus.queued.value, SimulationStatus.running.value]),
        )
        .values(
            status=SimulationStatus.cancelled.value,
            finished_at=utcnow(),
            lease_expires_at=None,
            error="cancelled by request",
        )
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return result.rowcount == 1
