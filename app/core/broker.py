"""Broker connection options shared by the API (which sends jobs) and the workers (which receive them).

For the embedded broker (kombu's SQLAlchemy transport on a SQLite file) two adjustments:

- the broker file is switched to WAL journaling (persistent in the file), so that the API's inserts and
  the workers' polling do not block each other and a commit costs no fsync of a rollback journal;
- the transport's polling interval becomes a setting (``TETHERNET_BROKER_POLLING_INTERVAL``). kombu's
  transport passes every transport option on to ``sqlalchemy.create_engine``, which refuses
  ``polling_interval``; :class:`SqlaTransport` keeps it for the poller only.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import kombu.transport
from kombu.transport import sqlalchemy as kombu_sqla

from app.core.config import Settings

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
                options["creator"] = _SqliteConnector(path)
            else:
                options["connect_args"] = {"timeout": SQLITE_TIMEOUT}
        return options
    if broker.startswith(("redis://", "rediss://")):
        return {"visibility_timeout": settings.broker_visibility_timeout}
    return {}


class _SqliteConnector:
    """``creator`` of the broker's engine: connections that wait for the lock and, in WAL mode, commit
    without an fsync (``synchronous=NORMAL``: a power cut may lose the last jobs sent, never corrupt
    the file; the rows of those jobs are in the results database)."""

    def __init__(self, path: str):
        self.path = path

    def __call__(self) -> sqlite3.Connection:
        connection = sqlite3.connect(self.path, timeout=SQLITE_TIMEOUT, check_same_thread=False)
        connection.execute("PRAGMA synchronous=NORMAL")
        return connection

    def __eq__(self, other) -> bool:
        return isinstance(other, _SqliteConnector) and other.path == self.path

    def __hash__(self) -> int:
        return hash(self.path)

    def __repr__(self) -> str:
        return f"_SqliteConnector({self.path!r})"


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
            connection.execute("PRAGMA journal_mode=WAL")
        finally:
            connection.close()
        _WAL_FILES.add(path)
    return path
