"""The Celery application. ``celery -A worker.celery_app worker`` and ``tethernet worker`` both use it.

Results live in SQL, so there is no result backend. Jobs are acknowledged after they finish
(``acks_late``), re-queued if the process running them dies (``reject_on_worker_lost``), and a worker
reserves one job at a time (prefetch 1), so a long run never holds other jobs hostage. The pool is
Celery's prefork pool guarded against a lost idle process (:mod:`worker.pool`), and every wait on the
broker is bounded (``TETHERNET_BROKER_TIMEOUT``).
"""

from __future__ import annotations

from celery import Celery

from app.core import broker
from app.core.config import Settings, get_settings


def celery_config(settings: Settings) -> dict:
    return {
        "broker_url": settings.resolved_broker_url,
        "broker_transport_options": broker.transport_options(settings),
        "broker_connection_retry_on_startup": True,
        "broker_connection_timeout": settings.broker_timeout,
        "task_publish_retry_policy": broker.publish_retry_policy(settings),
        "worker_pool": "worker.pool:TaskPool",
        "task_default_queue": settings.queue,
        "task_ignore_result": True,
        "result_backend": None,
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "task_acks_on_failure_or_timeout": True,
        "worker_prefetch_multiplier": 1,
        "task_soft_time_limit": settings.task_soft_time_limit,
        "task_time_limit": settings.task_time_limit,
        "worker_concurrency": settings.worker_concurrency,
        "worker_hijack_root_logger": False,
        "worker_send_task_events": False,
        "task_serializer": "json",
        "accept_content": ["json"],
        "worker_cancel_long_running_tasks_on_connection_loss": False,
    }


def make_celery(settings: Settings | None = None) -> Celery:
    settings = settings or get_settings()
    app = Celery("tethernet")
    app.conf.update(celery_config(settings))
    app.conf.imports = ("worker.tasks", "worker.campaign_tasks")
    return app


celery_app = make_celery()
