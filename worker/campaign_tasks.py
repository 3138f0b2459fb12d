"""The campaign chunk task: several member simulations run one after the other in one task, so that the
broker round trip and the task start-up are paid once per chunk instead of once per member.

Each member goes through the same :func:`worker.runner.execute` as a single simulation (claim, lease
heartbeats, idempotency, outcome stored on its row), so a chunk delivered twice, a member cancelled with
its campaign or a member re-sent alone by the sweeper are all handled the same way: a finished or
cancelled row is skipped. A failing member is stored as failed and the chunk goes on.

Lost workers: while a chunk runs, its members that are still ``queued`` carry a delivery deadline
(``lease_expires_at``) that a background thread of the task renews every third of
``TETHERNET_LEASE_SECONDS``. If the worker process dies mid-chunk (killed, out of memory), the renewals
stop, and once the deadline passes the sweeper of any live worker re-sends each of those members on its
own, as it does for a lost single simulation (the running member is recovered by its own lease). Before
a chunk starts its members have no deadline, so members waiting behind a long queue are never re-sent.

Time limits: each member has the per-run soft limit (``TETHERNET_TASK_SOFT_TIME_LIMIT``), enforced here
with a real-time interval timer around each member, since Celery's own limits apply to the whole task;
the hard limit of the task is the per-run one times the chunk length (set when the chunk is queued).
"""

from __future__ import annotations

import logging
import signal
import threading
from contextlib import contextmanager
from datetime import timedelta

from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy import update
from sqlalchemy.exc import OperationalError

from app.core.config import get_settings
from app.db.models import Simulation, Status, utcnow
from app.db.session import session_factory
from worker import names
from worker.celery_app import celery_app
from worker.runner import execute

log = logging.getLogger(__name__)


@contextmanager
def member_time_limit(seconds: float):
    """Raise ``SoftTimeLimitExceeded`` in this thread after ``seconds`` of wall time (main thread only;
    elsewhere, e.g. in a threads pool, no per-member limit is set)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def _expired(_signum, _frame):
        raise SoftTimeLimitExceeded(f"member over {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class ChunkLease(threading.Thread):
    """Keeps a delivery deadline on the chunk's members that are still queued, while the chunk runs."""

    def __init__(self, url: str, simulation_ids: list[str], lease_seconds: float):
        super().__init__(name="tethernet-chunk-lease", daemon=True)
        self.url = url
        self.waiting = list(simulation_ids)
        self.lease_seconds = lease_seconds
        self.stopped = threading.Event()
        self.lock = threading.Lock()

    def started(self, simulation_id: str) -> None:
        """``simulation_id`` is being run now (its own lease takes over)."""
        with self.lock:
            if simulation_id in self.waiting:
                self.waiting.remove(simulation_id)

    def renew(self) -> None:
        with self.lock:
            waiting = list(self.waiting)
        if not waiting:
            return
        session = session_factory(self.url)()
        try:
            for start in range(0, len(waiting), 500):
                session.execute(
                    update(Simulation)
                    .where(Simulation.id.in_(waiting[start : start + 500]), Simulation.status == Status.queued.value)
                    .values(lease_expires_at=utcnow() + timedelta(seconds=self.lease_seconds))
                    .execution_options(synchronize_session=False)
                )
            session.commit()
        finally:
            session.close()

    def run(self) -> None:
        while not self.stopped.wait(self.lease_seconds / 3.0):
            try:
                self.renew()
            except Exception:  # noqa: BLE001 - the next renewal tries again; the sweeper is the backstop
                log.exception("could not renew the delivery deadline of a campaign chunk")

    def stop(self) -> None:
        self.stopped.set()


def run_chunk(campaign_id: str, simulation_ids: list[str]) -> dict[str, int]:
    """Run the members in order; returns how many ended each way (for logs)."""
    from app.services.campaigns import refresh_status_by_id

    settings = get_settings()
    tally: dict[str, int] = {}
    lease = ChunkLease(settings.resolved_database_url, simulation_ids, settings.lease_seconds)
    lease.renew()
    lease.start()
    try:
        for simulation_id in simulation_ids:
            lease.started(simulation_id)
            with member_time_limit(settings.task_soft_time_limit):
                outcome = execute(simulation_id, settings, soft_limit_error=SoftTimeLimitExceeded)
            key = outcome.split(":")[0]
            tally[key] = tally.get(key, 0) + 1
    finally:
        lease.stop()
    session = session_factory(settings.resolved_database_url)()
    try:
        refresh_status_by_id(session, campaign_id)
    finally:
        session.close()
    log.info("campaign %s: chunk of %d members: %s", campaign_id, len(simulation_ids), tally)
    return tally


@celery_app.task(
    name=names.RUN_CAMPAIGN_CHUNK,
    bind=True,
    acks_late=True,
    reject_on_worker_lost=True,
    autoretry_for=(OperationalError,),
    retry_backoff=2,
    retry_backoff_max=60,
    max_retries=30,
)
def run_campaign_chunk(self, campaign_id: str, simulation_ids: list[str]) -> dict[str, int]:
    """Run the campaign members ``simulation_ids`` sequentially (idempotent: finished ones are skipped)."""
    return run_chunk(campaign_id, simulation_ids)
