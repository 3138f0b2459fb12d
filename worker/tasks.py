"""Celery tasks and worker signals."""

from __future__ import annotations

import logging

from celery import signals
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.exc import OperationalError

from app.core.config import get_settings
from app.core.tasks import RUN_SIMULATION
from app.db.session import forget_engines_after_fork
from worker.celery_app import celery_app
from worker.runner import execute
from worker.sweeper import Sweeper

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
    celery_app.send_task(RUN_SIMULATION, args=[simulation_id], queue=get_settings().queue)


_sweeper: Sweeper | None = None


@signals.worker_process_init.connect
def _child_started(**_kwargs) -> None:
    forget_engines_after_fork()
    import sim.massspring.engine  # noqa: F401  (load the compiled kernels before the first job)


@signals.worker_ready.connect
def _start_sweeper(**_kwargs) -> None:
    global _sweeper
    _sweeper = Sweeper(get_settings(), send_run)
    _sweeper.start()


@signals.worker_shutdown.connect
def _stop_sweeper(**_kwargs) -> None:
    if _sweeper is not None:
        _sweeper.stop()
