"""``tethernet serve`` (the API alone) and ``tethernet up`` (migrations, the API and one worker process
together, as ``make run`` uses it; Ctrl-C stops both)."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys

EXIT_REFUSED = 2
"""Exit status of ``tethernet serve|up`` when it refuses to listen without access control."""


def register(subparsers) -> None:
    serve = subparsers.add_parser("serve", help="Start the HTTP API (uvicorn)")
    _address_arguments(serve)
    serve.add_argument("--workers", type=int, default=1, help="uvicorn worker processes")
    serve.set_defaults(handler=_serve)

    up = subparsers.add_parser("up", help="Migrate, then start the API and one worker process together")
    _address_arguments(up)
    up.add_argument("--no-migrate", action="store_true", help="Do not run `tethernet db upgrade` first")
    up.set_defaults(handler=_up)


def _address_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default=os.environ.get("HOST", "127.0.0.1"), help="default $HOST or 127.0.0.1")
    parser.add_argument("--port", type=int, default=int(os.environ.get("PORT", "8000")), help="default $PORT or 8000")
    parser.add_argument("--log-level", default="info")


def _check_access(host: str) -> bool:
    """Log the access-control mode, pin it for the server's processes; False (after saying why) if the
    server must not start: listening beyond loopback with no access control and no TETHERNET_ALLOW_OPEN."""
    from app.api.auth import RefuseToStart, startup_mode
    from app.core.config import get_settings

    try:
        mode, message = startup_mode(get_settings(), host)
    except RefuseToStart as error:
        print(f"tethernet serve: {error}", file=sys.stderr, flush=True)
        return False
    print(f"tethernet: {message}", file=sys.stderr, flush=True)
    if mode != get_settings().auth:
        os.environ["TETHERNET_AUTH"] = mode  # read by the app factory, here and in uvicorn's workers
        get_settings.cache_clear()
    return True


def _serve(args: argparse.Namespace, checked: bool = False) -> int:
    import uvicorn

    if not checked and not _check_access(args.host):
        return EXIT_REFUSED
    uvicorn.run(
        "app.api.main:create_served_app",
        factory=True,
        host=args.host,
        port=args.port,
        workers=getattr(args, "workers", 1),
        log_level=args.log_level,
    )
    return 0


def _up(args: argparse.Namespace) -> int:
    from app.core.config import get_settings
    from app.db import migrate

    settings = get_settings()
    if not args.no_migrate:
        migrate.upgrade(settings.resolved_database_url)
    if not _check_access(args.host):
        return EXIT_REFUSED
    worker = subprocess.Popen([sys.executable, "-m", "tethernet", "worker"])
    # uvicorn re-raises the SIGTERM it caught once it has shut down, with the handler it found installed: the
    # default one would end this process before `finally` stops the worker (found: `kill <up>` left the worker
    # running). This handler turns it into SystemExit, so the worker is stopped on SIGTERM as on Ctrl-C.
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    print(
        f"tethernet: API on http://{args.host}:{args.port} (docs at /docs), worker pid {worker.pid}; Ctrl-C stops both",
        flush=True,
    )
    try:
        _serve(args, checked=True)
    except KeyboardInterrupt:
        pass
    finally:
        _stop(worker)
    return 0


def _exit_on_sigterm(signum, frame) -> None:
    raise SystemExit(128 + signum)


def _stop(process: subprocess.Popen, timeout: float = 20.0) -> None:
    if process.poll() is not None:
        return
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
