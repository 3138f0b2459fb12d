"""Broker connection options shared by the API (which sends jobs) and the workers (which receive them).

For the embedded broker (kombu's SQLAlchemy transport on a SQLite file) two adjustments:

- the broker file is switched to WAL journaling (persistent in the file), so that the API's inserts and
  the workers' polling do not block each other and a commit costs no fsync of a rollback journal;
- the transport's polling interval becomes a setting (``TETHERNET_BROKER_POLLING_INTERVAL``). kombu's
  transport passes every transport option on to ``sqlalchemy.create_engine``, which refuses
  ``polling_interval``; :class:`SqlaTransport` keeps it for the poller only.
"""

from __future__ import annotations

import base64
import json
import sqlite3
from collections.abc import Iterable
from pathlib import Path

import kombu.transport
from kombu.transport import sqlalchemy as kombu_sqla

from app.core.config import Settings
from app.core.sqlite_wal import enable_wal

SQLITE_TIMEOUT = 30.0
"""Seconds to wait for the broker file's lock instead of failing [s]."""


class SqlaChannel(kombu_sqla.Channel):
    def _engine_from_config(self):
        client = self.connection.client
        saved = client.transport_options
        client.transport_options = {k: v for k, v in saved.items() if k != "polling_interval"}
        try:
            return super()._engine_from_config()
        finally:
            client.transport_options = saved


class SqlaTransport(kombu_sqla.Transport):
    Channel = SqlaChannel


def _register() -> None:
    target = f"{__name__}:SqlaTransport"
    kombu.transport.TRANSPORT_ALIASES["sqla"] = target
    kombu.transport.TRANSPORT_ALIASES["sqlalchemy"] = target


def transport_options(settings: Settings) -> dict:
    broker = settings.resolved_broker_url
    if broker.startswith(("sqla+", "sqlalchemy+")):
        _register()
        options: dict = {"polling_interval": settings.broker_polling_interval}
        if "sqlite" in broker.split("://", 1)[0]:
            path = _use_wal(broker)
            if path:
                options["creator"] = _SqliteConnector(path, settings.database_timeout)
            else:
                options["connect_args"] = {"timeout": settings.database_timeout}
        return options
    if broker.startswith(("redis://", "rediss://")):
        # Bounded waits: a frozen Redis (SIGSTOP) answers no read; the socket timeout turns that into an
        # error within seconds. It must exceed kombu's BRPOP timeout (1 s) of an idle worker.
        return {
            "visibility_timeout": settings.broker_visibility_timeout,
            "socket_timeout": max(settings.broker_timeout, 2.0),
            "socket_connect_timeout": settings.broker_timeout,
            "socket_keepalive": True,
            "retry_on_timeout": False,
        }
    return {}


def publish_retry_policy(settings: Settings) -> dict:
    """Celery's publish retries: one retry after a short pause, so that a send gives up within about
    two broker timeouts instead of hanging."""
    return {"max_retries": 1, "interval_start": 0.2, "interval_step": 0.5, "interval_max": 0.5}


class _SqliteConnector:
    """``creator`` of the broker's engine: connections that wait for the lock and, in WAL mode, commit
    without an fsync (``synchronous=NORMAL``: a power cut may lose the last jobs sent, never corrupt
    the file; the rows of those jobs are in the results database)."""

    def __init__(self, path: str, timeout: float = SQLITE_TIMEOUT):
        self.path = path
        self.timeout = timeout

    def __call__(self) -> sqlite3.Connection:
        connection = sqlite3.connect(self.path, timeout=self.timeout, check_same_thread=False)
        connection.execute("PRAGMA synchronous=NORMAL")
        return connection

    def __eq__(self, other) -> bool:
        return isinstance(other, _SqliteConnector) and (other.path, other.timeout) == (self.path, self.timeout)

    def __hash__(self) -> int:
        return hash((self.path, self.timeout))

    def __repr__(self) -> str:
        return f"_SqliteConnector({self.path!r}, {self.timeout!r})"


_WAL_FILES: set[str] = set()


def _use_wal(broker_url: str) -> str | None:
    """Switch the broker file to WAL (once per process); returns its path, None for memory or no file."""
    path = broker_url.split(":///", 1)[1] if ":///" in broker_url else ""
    if not path or path == ":memory:":
        return None
    if path not in _WAL_FILES:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        connection = sqlite3.connect(path, timeout=SQLITE_TIMEOUT)
        try:
            enable_wal(connection, SQLITE_TIMEOUT)
        finally:
            connection.close()
        _WAL_FILES.add(path)
    return path


# ---------------------------------------------------------------------------------------- inspection
# The reconciler (worker.sweeper) re-sends a job only once no message for it can still be delivered: it
# asks the broker which rows have a message waiting. Message layout (kombu's JSON envelope, body base64
# of Celery's [args, kwargs, embed]): a run names its row in args[0], a campaign chunk its rows in args[1].


def _rows_of(envelope: dict) -> list[str]:
    try:
        headers = envelope.get("headers") or {}
        body = envelope["body"]
        if (envelope.get("properties") or {}).get("body_encoding") == "base64":
            body = base64.b64decode(body)
        args = json.loads(body)[0]
        task = headers.get("task", "")
    except (KeyError, ValueError, TypeError, IndexError):
        return []
    if task.endswith("run_simulation") and args:
        return [str(args[0])]
    if task.endswith("run_campaign_chunk") and len(args) > 1:
        return [str(i) for i in args[1]]
    return []


class Unavailable(Exception):
    """The broker could not be inspected (down, or frozen past the timeout)."""


def waiting_rows(settings: Settings) -> set[str]:
    """Ids of the rows that have a message waiting in the job queue (not yet taken by a worker)."""
    url = settings.resolved_broker_url
    try:
        if url.startswith(("redis://", "rediss://")):
            client = redis_client(settings)
            try:
                return {row for raw in client.lrange(settings.queue, 0, -1) for row in _rows_of(json.loads(raw))}
            finally:
                client.close()
        if url.startswith(("sqla+", "sqlalchemy+")):
            with _sql_engine(settings).connect() as connection:
                payloads = connection.exec_driver_sql(
                    "SELECT m.payload FROM kombu_message m JOIN kombu_queue q ON m.queue_id = q.id "
                    "WHERE q.name = ? AND m.visible = 1" if "sqlite" in url.split("://")[0] else
                    "SELECT m.payload FROM kombu_message m JOIN kombu_queue q ON m.queue_id = q.id "
                    "WHERE q.name = %s AND m.visible", (settings.queue,)
                ).scalars().all()
            return {row for raw in payloads for row in _rows_of(json.loads(raw))}
    except Exception as error:  # noqa: BLE001 - the caller skips this pass
        if "no such table" in str(error):
            return set()  # nothing was ever sent
        raise Unavailable(type(error).__name__) from error
    raise Unavailable(f"cannot inspect a {url.split(':', 1)[0]} broker")


def waiting_count(settings: Settings) -> int:
    """How many messages wait in the job queue."""
    url = settings.resolved_broker_url
    try:
        if url.startswith(("redis://", "rediss://")):
            client = redis_client(settings)
            try:
                return int(client.llen(settings.queue))
            finally:
                client.close()
        if url.startswith(("sqla+", "sqlalchemy+")):
            with _sql_engine(settings).connect() as connection:
                return int(connection.exec_driver_sql(
                    "SELECT COUNT(*) FROM kombu_message m JOIN kombu_queue q ON m.queue_id = q.id "
                    + ("WHERE q.name = ? AND m.visible = 1" if "sqlite" in url.split("://")[0]
                       else "WHERE q.name = %s AND m.visible"), (settings.queue,)
                ).scalar_one())
    except Exception as error:  # noqa: BLE001
        if "no such table" in str(error):
            return 0
        raise Unavailable(type(error).__name__) from error
    raise Unavailable(f"cannot inspect a {url.split(':', 1)[0]} broker")


def forget_taken(settings: Settings, rows: Iterable[str]) -> int:
    """Redis: drop the unacknowledged copies of messages that name only ``rows`` (taken by a worker that
    died before claiming them), so that they are not restored after the visibility timeout once the rows
    have been sent again. The SQL broker keeps no such copies. Returns how many were dropped."""
    if not settings.resolved_broker_url.startswith(("redis://", "rediss://")):
        return 0
    rows = set(rows)
    client = redis_client(settings)
    dropped = 0
    try:
        for tag, raw in client.hgetall("unacked").items():
            try:
                envelope, _exchange, routing_key = json.loads(raw)
            except (ValueError, TypeError):
                continue
            named = _rows_of(envelope)
            if routing_key == settings.queue and named and set(named) <= rows:
                client.hdel("unacked", tag)
                client.zrem("unacked_index", tag)
                dropped += 1
    finally:
        client.close()
    return dropped


def prune_delivered(settings: Settings) -> int:
    """SQL broker: delete messages already delivered (kombu marks them ``visible = 0`` and keeps them for
    ever). Returns how many were deleted."""
    url = settings.resolved_broker_url
    if not url.startswith(("sqla+", "sqlalchemy+")):
        return 0
    try:
        with _sql_engine(settings).begin() as connection:
            return connection.exec_driver_sql(
                "DELETE FROM kombu_message WHERE visible = 0" if "sqlite" in url.split("://")[0]
                else "DELETE FROM kombu_message WHERE NOT visible"
            ).rowcount
    except Exception as error:  # noqa: BLE001
        if "no such table" in str(error):
            return 0
        raise Unavailable(type(error).__name__) from error


def redis_client(settings: Settings):
    import redis

    return redis.Redis.from_url(
        settings.resolved_broker_url,
        socket_timeout=settings.broker_timeout,
        socket_connect_timeout=settings.broker_timeout,
    )


_SQL_ENGINES: dict = {}


def _sql_engine(settings: Settings):
    from sqlalchemy import create_engine

    url = settings.resolved_broker_url.split("+", 1)[1]
    engine = _SQL_ENGINES.get(url)
    if engine is None:
        options = transport_options(settings)
        creator = options.get("creator")
        engine = create_engine(url, creator=creator) if creator else create_engine(url)
        _SQL_ENGINES[url] = engine
    return engine
