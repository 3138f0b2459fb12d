"""The database is the source of truth for what must run. Each worker runs a :class:`Sweeper` thread in
its main process that, every ``TETHERNET_SWEEP_INTERVAL``:

1. beats the worker's heartbeat into ``workers`` (``/v1/health`` counts live workers);
2. recovers jobs whose worker died: rows ``running`` past their lease are put back to ``queued`` (or
   failed once they have used up ``TETHERNET_MAX_ATTEMPTS``);
3. reconciles the queue with the broker: a ``queued`` row that no worker holds (no live lease) and whose
   last send (``sent_at``) is older than ``TETHERNET_RESEND_DELAY`` is sent again, but only if no message
   for it is waiting in the broker, seen on two passes in a row (a message taken by a worker between the
   broker's answer and the claim is not mistaken for a lost one). This covers an API killed between
   saving a row and queueing it (the outbox: a row is saved before its message is sent), a broker that
   lost its messages (Redis restarted without persistence), and a worker killed after taking a message
   but before claiming its row. A job waiting behind a backlog has its message in the broker and is never
   re-sent. Each send is recorded (``sent_at``, ``send_count``), and a conditional update lets only one
   worker's sweeper send it;
4. finishes campaigns whose members have all ended, and prunes the broker's delivered messages and old
   idempotency keys;
5. watches its own consumer (:class:`ConsumerWatch`): a worker with free pool slots that takes nothing
   while messages wait in the broker for longer than ``TETHERNET_RESEND_DELAY`` is wedged (seen: a failed
   acknowledgement, Redis frozen mid-ack, leaves kombu counting a message in flight for ever, and with
   prefetch 1 the consumer never fetches again); it restarts itself like :mod:`worker.pool` does.

Duplicate messages stay harmless: only one delivery can claim a row.
"""

from __future__ import annotations

import logging
import os
import random
import socket
import threading
from collections.abc import Callable
from datetime import timedelta

from sqlalchemy import delete, func, or_, select, update

from app.core import broker
from app.core.config import Settings
from app.db.campaign_status import refresh_status
from app.db.models import Campaign, IdempotencyKey, Simulation, WorkerRow, utcnow
from app.db.session import session_factory
from app.db.statuses import SimulationStatus
from worker import jobs

log = logging.getLogger(__name__)

BATCH = 500
IDEMPOTENCY_KEEP = timedelta(hours=24)
"""How long the first answer to a POST with an ``Idempotency-Key`` is kept."""


def _unheld(now):
    return or_(Simulation.lease_expires_at.is_(None), Simulation.lease_expires_at < now)


def sweep_once(settings: Settings, send: Callable[[str], None]) -> list[str]:
    """Put the running rows whose lease has expired back to ``queued`` and send them again (or give up on
    them); returns the ids sent again."""
    session = session_factory(settings.resolved_database_url)()
    sent: list[str] = []
    try:
        now = utcnow()
        stale = session.execute(
            select(Simulation.id, Simulation.attempts)
            .where(Simulation.status == SimulationStatus.running.value, Simulation.lease_expires_at < now)
            .limit(BATCH)
        ).all()
        for simulation_id, attempts in stale:
            if attempts >= settings.max_attempts:
                row = session.get(Simulation, simulation_id)
                if row is not None and row.status == SimulationStatus.running:
                    jobs._give_up(session, row, settings.max_attempts)
                continue
            result = session.execute(
                update(Simulation)
                .where(
                    Simulation.id == simulation_id,
                    Simulation.status == SimulationStatus.running.value,
                    Simulation.attempts == attempts,
                    Simulation.lease_expires_at < now,
                )
                .values(
                    status=SimulationStatus.queued.value,
                    worker=None,
                    progress=0.0,
                    lease_expires_at=None,
                    sent_at=now,
                    send_count=Simulation.send_count + 1,
                )
                .execution_options(synchronize_session=False)
            )
            session.commit()
            if result.rowcount == 1:
                _forget_taken(settings, [simulation_id])
                send(simulation_id)
                sent.append(simulation_id)
                log.warning("simulation %s: running past its lease, sent again", simulation_id)
    finally:
        session.close()
    return sent


def _forget_taken(settings: Settings, rows: list[str]) -> None:
    """Drop the broker's unacknowledged copies of the lost messages of ``rows`` (Redis would restore them
    after its visibility timeout), so that the new send is the only message in flight."""
    try:
        broker.forget_taken(settings, rows)
    except Exception:  # noqa: BLE001 - a later duplicate delivery is skipped by the claim anyway
        log.warning("could not drop the unacknowledged messages of %d re-sent job(s)", len(rows))


class Reconciler:
    """Step 3 of the module docstring; keeps the rows found missing from the broker on its last pass."""

    def __init__(self, settings: Settings, send: Callable[[str], None],
                 waiting: Callable[[Settings], set[str]] = broker.waiting_rows):
        self.settings = settings
        self.send = send
        self.waiting = waiting
        self.suspects: set[str] = set()

    def candidates(self, session) -> dict[str, int]:
        """Queued rows nobody holds, last sent more than ``resend_delay`` ago: id -> send_count."""
        now = utcnow()
        before = now - timedelta(seconds=self.settings.resend_delay)
        rows = session.execute(
            select(Simulation.id, Simulation.send_count)
            .where(
                Simulation.status == SimulationStatus.queued.value,
                _unheld(now),
                func.coalesce(Simulation.sent_at, Simulation.created_at) < before,
            )
            .order_by(Simulation.created_at)
            .limit(BATCH)
        ).all()
        return dict(rows)

    def run_once(self) -> list[str]:
        """Returns the ids sent again."""
        session = session_factory(self.settings.resolved_database_url)()
        try:
            candidates = self.candidates(session)
            if not candidates:
                self.suspects = set()
                return []
            try:
                waiting = self.waiting(self.settings)
            except broker.Unavailable as error:
                log.warning("broker not inspectable (%s): no job re-sent in this pass", error)
                return []
            missing = set(candidates) - waiting
            lost, self.suspects = missing & self.suspects, missing - self.suspects
            sent = []
            now = utcnow()
            for simulation_id in sorted(lost):
                result = session.execute(
                    update(Simulation)
                    .where(
                        Simulation.id == simulation_id,
                        Simulation.status == SimulationStatus.queued.value,
                        Simulation.send_count == candidates[simulation_id],
                        _unheld(now),
                    )
                    .values(sent_at=now, send_count=Simulation.send_count + 1)
                    .execution_options(synchronize_session=False)
                )
                session.commit()
                if result.rowcount == 1:
                    sent.append(simulation_id)
            if sent:
                _forget_taken(self.settings, sent)
                for simulation_id in sent:
                    self.send(simulation_id)
                log.warning("%d queued job(s) had no message in the broker: sent again", len(sent))
            return sent
        finally:
            session.close()


def finish_campaigns(settings: Settings) -> int:
    """Store the final status of campaigns whose members have all ended (whoever ran the last one)."""
    session = session_factory(settings.resolved_database_url)()
    finished = 0
    try:
        active = (
            select(Simulation.id)
            .where(
                Simulation.campaign_id == Campaign.id,
                Simulation.status.in_([SimulationStatus.queued.value, SimulationStatus.running.value]),
            )
            .exists()
        )
        for campaign in session.execute(
            select(Campaign).where(Campaign.finished_at.is_(None), ~active).limit(50)
        ).scalars():
            refresh_status(session, campaign)
            finished += 1
    finally:
        session.close()
    return finished


def prune(settings: Settings) -> None:
    session = session_factory(settings.resolved_database_url)()
    try:
        session.execute(delete(IdempotencyKey).where(IdempotencyKey.created_at < utcnow() - IDEMPOTENCY_KEEP))
        session.commit()
    finally:
        session.close()
    broker.prune_delivered(settings)


class ConsumerWatch:
    """Step 5 of the module docstring."""

    def __init__(self, settings: Settings, concurrency: int, on_wedged: Callable[[], None],
                 active: Callable[[], int] | None = None, waiting: Callable[[Settings], int] = broker.waiting_count):
        self.settings = settings
        self.concurrency = concurrency
        self.on_wedged = on_wedged
        self.active = active or _active_requests
        self.waiting = waiting
        self.since: float | None = None

    def check(self, now: float | None = None) -> bool:
        """True (and ``on_wedged`` called) when the consumer has been idle with messages waiting too long."""
        import time

        now = time.monotonic() if now is None else now
        try:
            starving = self.active() < self.concurrency and self.waiting(self.settings) > 0
        except broker.Unavailable:
            starving = False  # the broker is down, not this worker
        if not starving:
            self.since = None
            return False
        if self.since is None:
            self.since = now
            return False
        if now - self.since < max(self.settings.resend_delay, 3.0):
            return False
        log.critical("this worker has taken no job for %.0f s while jobs wait in the broker: its consumer is "
                     "wedged; restarting it", now - self.since)
        self.on_wedged()
        return True


def _active_requests() -> int:
    from celery.worker import state

    return len(state.active_requests) + len(state.reserved_requests)


class Heartbeat:
    """The worker's row in ``workers``."""

    def __init__(self, settings: Settings, name: str, pool: str, concurrency: int):
        self.settings = settings
        self.name = name
        self.values = {"pid": os.getpid(), "pool": pool, "concurrency": concurrency}

    def beat(self) -> None:
        session = session_factory(self.settings.resolved_database_url)()
        try:
            now = utcnow()
            updated = session.execute(
                update(WorkerRow).where(WorkerRow.name == self.name).values(heartbeat_at=now, **self.values)
                .execution_options(synchronize_session=False)
            ).rowcount
            if not updated:
                session.add(WorkerRow(name=self.name, started_at=now, heartbeat_at=now, **self.values))
            session.commit()
            # Rows of workers silent for a day are forgotten.
            session.execute(delete(WorkerRow).where(WorkerRow.heartbeat_at < now - timedelta(days=1)))
            session.commit()
        finally:
            session.close()

    def remove(self) -> None:
        session = session_factory(self.settings.resolved_database_url)()
        try:
            session.execute(delete(WorkerRow).where(WorkerRow.name == self.name))
            session.commit()
        finally:
            session.close()


def worker_name(node: str) -> str:
    return f"{node} ({socket.gethostname()}:{os.getpid()})"


class Sweeper(threading.Thread):
    """Daemon thread: heartbeat, lease sweep, reconciliation, campaigns, pruning, every
    ``settings.sweep_interval`` (with jitter); a failing step is logged and tried again next time."""

    def __init__(self, settings: Settings, send: Callable[[str], None], heartbeat: Heartbeat | None = None,
                 watch: ConsumerWatch | None = None):
        super().__init__(name="tethernet-sweeper", daemon=True)
        self.settings = settings
        self.send = send
        self.heartbeat = heartbeat
        self.watch = watch
        self.reconciler = Reconciler(settings, send)
        self.stopped = threading.Event()
        self.passes = 0

    def run(self) -> None:
        while not self.stopped.is_set():
            steps = [sweep_once, lambda _s, _send: self.reconciler.run_once(), lambda s, _send: finish_campaigns(s)]
            if self.heartbeat is not None:
                steps.insert(0, lambda _s, _send: self.heartbeat.beat())
            if self.watch is not None:
                steps.append(lambda _s, _send: self.watch.check())
            if self.passes % 30 == 0:
                steps.append(lambda s, _send: prune(s))
            for step in steps:
                if self.stopped.is_set():
                    break
                try:
                    step(self.settings, self.send)
                except Exception:
                    log.exception("sweeper step failed; will try again")
            self.passes += 1
            self.stopped.wait(min(self.settings.sweep_interval, self.settings.lease_seconds / 3)
                              * random.uniform(0.8, 1.2))

    def stop(self) -> None:
        self.stopped.set()
