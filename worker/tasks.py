"""Celery tasks and worker signals."""

from __future__ import annotations

import logging

from celery import signals
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.exc import OperationalError

from app.core.config import get_settings
from app.core.tasks import RUN_SIMULATION
from app.db.session import forget_engines_after_fork
from app.services import queue
from worker.celery_app import celery_app
from worker.pool import restart_this_worker
from worker.runner import execute
from worker.sweeper import ConsumerWatch, Heartbeat, Sweeper, worker_name

log = logging.getLogger(__name__)


@celery_app.task(
    name=RUN_SIMULATION,
    bind=True,
    acks_late=True,
    reject_on_worker_lost=True,
    autoretry_for=(OperationalError,),
    retry_backoff=2,
    retry_backoff_max=60,
    max_retries=30,
)
def run_simulation(self, simulation_id: str) -> str:
    """Run the ``simulations`` row ``simulation_id`` (idempotent: a finished row is not run again). A
    database outage is retried with backoff; every other outcome is written to the row."""
    return execute(simulation_id, get_settings(), soft_limit_error=SoftTimeLimitExceeded)


def send_run(simulation_id: str) -> None:
    queue.send_run(get_settings(), simulation_id)


_sweeper: Sweeper | None = None


@signals.worker_process_init.connect
def _child_started(**_kwargs) -> None:
    forget_engines_after_fork()
    import sim.massspring.engine  # noqa: F401  (load the compiled kernels before the first job)


@signals.worker_ready.connect
def _start_sweeper(sender=None, **_kwargs) -> None:
    global _sweeper
    settings = get_settings()
    node = getattr(sender, "hostname", None) or "worker"
    pool = getattr(getattr(sender, "pool", None), "__class__", type(None)).__module__
    concurrency = getattr(getattr(sender, "pool", None), "limit", None) or settings.worker_concurrency
    heartbeat = Heartbeat(settings, worker_name(node), "prefork" if "pool" in pool else pool, int(concurrency))
    watch = ConsumerWatch(settings, int(concurrency), restart_this_worker)
    _sweeper = Sweeper(settings, send_run, heartbeat, watch)
    _sweeper.start()


@signals.worker_shutdown.connect
def _stop_sweeper(**_kwargs) -> None:
    if _sweeper is not None:
        _sweeper.stop()
        if _sweeper.heartbeat is not None:
            try:
                _sweeper.heartbeat.remove()
            except Exception:  # noqa: BLE001 - it ages out of /v1/health anyway
                log.warning("could not remove this worker's heartbeat row")
