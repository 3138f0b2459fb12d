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
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    import os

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
