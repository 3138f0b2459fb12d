"""Sending jobs to the workers. The API knows the task by name only (``app.core.tasks``); it never runs a
simulation itself."""

from __future__ import annotations

from celery import Celery

from app.core import broker
from app.core.config import Settings
from app.core.tasks import RUN_SIMULATION

_CLIENTS: dict[tuple[str, str], Celery] = {}


def _client(broker_url: str, options: dict) -> Celery:
    key = (broker_url, repr(sorted(options.items())))
    if key in _CLIENTS:
        return _CLIENTS[key]
    client = _CLIENTS[key] = Celery("tethernet-api")
    client.conf.update(
        broker_url=broker_url,
        broker_transport_options=options,
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=5,
        task_ignore_result=True,
        result_backend=None,
    )
    return client


def client(settings: Settings) -> Celery:
    return _client(settings.resolved_broker_url, broker.transport_options(settings))


def send_run(settings: Settings, simulation_id: str) -> None:
    """Queue the run of one row; raises if the broker cannot be reached (after a short retry)."""
    client(settings).send_task(
        RUN_SIMULATION,
        args=[simulation_id],
        queue=settings.queue,
        retry=True,
        retry_policy={"max_retries": 2, "interval_start": 0.2, "interval_step": 0.5, "interval_max": 1.0},
    )


def broker_reachable(settings: Settings, timeout: float = 3.0) -> tuple[bool, str]:
    """Open a connection to the broker (for the health check)."""
    try:
        with client(settings).connection_for_write() as connection:
            connection.ensure_connection(max_retries=1, timeout=timeout)
        return True, "ok"
    except Exception as error:  # noqa: BLE001 - reported, not raised
        return False, f"{type(error).__name__}: {error}"
