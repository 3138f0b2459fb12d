"""Recovery of jobs whose worker died: rows ``running`` past their lease are queued and sent again (or
failed once they have used up ``max_attempts``). Each worker runs :func:`sweep_once` periodically in a
background thread of its main process, so no row stays ``running`` for ever while any worker is up.

A re-queued row keeps a delivery deadline in ``lease_expires_at``: should its new message be lost too
(the broker unreachable, or the worker that fetched it killed before it started), the next sweep sends it
again. Duplicate messages are harmless: only one delivery can claim a row.
"""

from __future__ import annotations

import logging
import random
import threading
from collections.abc import Callable
from datetime import timedelta

from sqlalchemy import or_, select, update

from app.core.config import Settings
from app.db.models import Simulation, Status, utcnow
from app.db.session import session_factory
from worker import jobs

log = logging.getLogger(__name__)

BATCH = 200


def sweep_once(settings: Settings, send: Callable[[str], None]) -> list[str]:
    """Re-queue (or give up on) the lost jobs; returns the ids sent again."""
    session = session_factory(settings.resolved_database_url)()
    sent: list[str] = []
    try:
        now = utcnow()
        stale = session.execute(
            select(Simulation.id, Simulation.status, Simulation.attempts)
            .where(
                or_(Simulation.status == Status.running.value, Simulation.status == Status.queued.value),
                Simulation.lease_expires_at < now,
            )
            .limit(BATCH)
        ).all()
        for simulation_id, status, attempts in stale:
            if status == Status.running and attempts >= settings.max_attempts:
                row = session.get(Simulation, simulation_id)
                if row is not None and row.status == Status.running:
                    jobs._give_up(session, row, settings.max_attempts)
                continue
            result = session.execute(
                update(Simulation)
                .where(
                    Simulation.id == simulation_id,
                    Simulation.status == status,
                    Simulation.attempts == attempts,
                    Simulation.lease_expires_at < now,
                )
                .values(
                    status=Status.queued.value,
                    worker=None,
                    progress=0.0,
                    lease_expires_at=now + timedelta(seconds=settings.lease_seconds),
                )
                .execution_options(synchronize_session=False)
            )
            session.commit()
            if result.rowcount == 1:
                send(simulation_id)
                sent.append(simulation_id)
                log.warning("simulation %s: %s past its lease, sent again", simulation_id, status)
    finally:
        session.close()
    return sent


class Sweeper(threading.Thread):
    """Daemon thread calling :func:`sweep_once` every ``settings.sweep_interval`` (with jitter)."""

    def __init__(self, settings: Settings, send: Callable[[str], None]):
        super().__init__(name="tethernet-sweeper", daemon=True)
        self.settings = settings
        self.send = send
        self.stopped = threading.Event()

    def run(self) -> None:
        while not self.stopped.is_set():
            try:
                sweep_once(self.settings, self.send)
            except Exception:
                log.exception("sweep failed; will try again")
            self.stopped.wait(self.settings.sweep_interval * random.uniform(0.8, 1.2))

    def stop(self) -> None:
        self.stopped.set()
