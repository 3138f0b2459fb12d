"""Sending jobs to the workers. The API knows the task by name only (``app.core.tasks``); it never runs a
simulation itself. Every wait is bounded (``TETHERNET_BROKER_TIMEOUT``, one publish retry), so a frozen
broker costs a request a few seconds and a 503, never a hang."""

from __future__ import annotations

from celery import Celery

from app.core import broker
from app.core.config import Settings
from app.core.tasks import RUN_SIMULATION

_CLIENTS: dict[tuple[str, str], Celery] = {}


def _client(broker_url: str, options: dict, timeout: float) -> Celery:
    key = (broker_url, repr(sorted(options.items())))
    if key in _CLIENTS:
        return _CLIENTS[key]
    client = _CLIENTS[key] = Celery("tethernet-api")
    client.conf.update(
        broker_url=broker_url,
        broker_transport_options=options,
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=timeout,
        broker_connection_max_retries=1,
        task_ignore_result=True,
        result_backend=None,
    )
    return client


def client(settings: Settings) -> Celery:
    return _client(settings.resolved_broker_url, broker.transport_options(settings), settings.broker_timeout)


def send_run(settings: Settings, simulation_id: str) -> None:
    """Queue the run of one row; raises if the broker cannot be reached (after one short retry)."""
    client(settings).send_task(
        RUN_SIMULATION,
        args=[simulation_id],
        queue=settings.queue,
        retry=True,
        retry_policy=broker.publish_retry_policy(settings),
    )


def describe_error(error: BaseException) -> str:
    """What went wrong, without the driver's message (which names hosts, ports and users)."""
    name = type(error).__name__
    text = str(error).lower()
    if "timeout" in name.lower() or "timed out" in text:
        return "unreachable: no answer within the timeout"
    if "refused" in text:
        return "unreachable: connection refused"
    return f"unreachable ({name})"


def broker_reachable(settings: Settings) -> tuple[bool, str]:
    """Open a connection to the broker (for the health check), within ``TETHERNET_BROKER_TIMEOUT``."""
    if settings.resolved_broker_url.startswith(("redis://", "rediss://")):
        try:
            connection = broker.redis_client(settings)
            try:
                connection.ping()
            finally:
                connection.close()
            return True, "ok"
        except Exception as error:  # noqa: BLE001 - reported, not raised
            return False, describe_error(error)
    try:
        with client(settings).connection_for_write() as connection:
            connection.ensure_connection(max_retries=1, timeout=settings.broker_timeout)
        return True, "ok"
    except Exception as error:  # noqa: BLE001 - reported, not raised
        return False, describe_error(error)
