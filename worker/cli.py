"""``tethernet worker``: start a Celery worker on the configured broker and database.

Before it takes a job the worker compiles every kernel (or loads them from numba's on-disk cache), in its
main process, so that the pool processes forked from it start with them (:func:`sim.warmup.warm_up_in_processes`:
compiled side by side in one process per engine where there are two cores or more, then loaded here): no
job pays for compiling, and the run time stored for a job is the time it ran. Once the warm-up is done and
Celery consumes the queue, the worker logs ``worker ready`` (with the warm-up's duration): scripts can wait
for that line.
"""

from __future__ import annotations

import argparse
import logging
import time

log = logging.getLogger("tethernet.worker")

READY_LINE = "worker ready"
"""The log line a started worker prints once it takes jobs."""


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
    from app.db.models import WorkerRow, utcnow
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

    from celery import signals

    from app.core.config import get_settings
    from sim.warmup import warm_up_in_processes
    from worker.tasks import celery_app

    logging.basicConfig(level=args.loglevel.upper(), format="[%(asctime)s: %(levelname)s/%(name)s] %(message)s")
    settings = get_settings()
    concurrency = args.concurrency or settings.worker_concurrency
    name = args.name or f"tethernet-{os.getpid()}@%h"
    # WARNING, so that a user waiting for a first job sees why it stays queued (the first start compiles).
    log.warning("%s: compiling or loading the engines' kernels before taking jobs (a first start on a machine "
                "compiles them: minutes; later starts load them from numba's cache in seconds)", name)
    started = time.perf_counter()
    engines = warm_up_in_processes()
    warm_seconds = time.perf_counter() - started

    @signals.worker_ready.connect(weak=False)
    def _announce(**_kwargs) -> None:
        # WARNING, so that it shows at every log level the worker is started with.
        log.warning(
            "%s: kernels of %s compiled or loaded in %.2f s; %d process(es) on queue %s",
            READY_LINE, ", ".join(engines) or "no engine", warm_seconds, concurrency, settings.queue,
        )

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
