"""``tethernet worker``: start a Celery worker on the configured broker and database."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser("worker", help="Start a worker that runs queued simulations")
    parser.add_argument(
        "--concurrency", type=int, default=None, help="Worker processes (default TETHERNET_WORKER_CONCURRENCY)"
    )
    parser.add_argument("--name", default=None, help="Celery node name (default tethernet-<pid>@<host>)")
    parser.add_argument("--loglevel", default="INFO")
    parser.add_argument(
        "--healthcheck",
        action="store_true",
        help="Do not start a worker: exit 0 if a worker on this host has beaten its heartbeat within "
        "TETHERNET_LEASE_SECONDS, 1 otherwise (a container healthcheck)",
    )
    parser.set_defaults(handler=_handle)


def healthcheck() -> int:
    import socket
    from datetime import timedelta

    from sqlalchemy import select

    from app.core.config import get_settings
    from app.db.delivery_models import WorkerRow
    from app.db.models import utcnow
    from app.db.session import session_factory

    settings = get_settings()
    session = session_factory(settings.resolved_database_url)()
    try:
        fresh = utcnow() - timedelta(seconds=settings.lease_seconds)
        names = session.execute(select(WorkerRow.name).where(WorkerRow.heartbeat_at > fresh)).scalars().all()
    except Exception as error:  # noqa: BLE001 - unhealthy, with the reason
        print(f"unhealthy: the database cannot be read ({type(error).__name__})")
        return 1
    finally:
        session.close()
    host = socket.gethostname()
    mine = [name for name in names if f"({host}:" in name]
    print(f"healthy: {', '.join(mine)}" if mine else f"unhealthy: no worker on {host} beat its heartbeat")
    return 0 if mine else 1


def _handle(args: argparse.Namespace) -> int:
    import os

    if args.healthcheck:
        return healthcheck()

    from app.core.config import get_settings
    from worker.tasks import celery_app

    settings = get_settings()
    concurrency = args.concurrency or settings.worker_concurrency
    name = args.name or f"tethernet-{os.getpid()}@%h"
    celery_app.worker_main(
        [
            "worker",
            f"--loglevel={args.loglevel}",
            f"--concurrency={concurrency}",
            f"--queues={settings.queue}",
            f"--hostname={name}",
            "--without-gossip",
            "--without-mingle",
            "--without-heartbeat",
        ]
    )
    return 0
