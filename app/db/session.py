"""Engines and sessions. SQLite gets WAL journaling and a busy timeout so that the API and the worker
processes can write the same file.

Every wait on the database is bounded by ``TETHERNET_DATABASE_TIMEOUT``: SQLite's busy timeout; for
PostgreSQL libpq's ``connect_timeout``, TCP keepalives, a server-side ``statement_timeout`` and a
client-side limit on each round trip (:class:`BoundedConnection`). The last one matters for a frozen
server (SIGSTOP): its kernel still accepts connections and acknowledges packets, so no socket-level
timeout ever fires and only the client can give up.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker


def _timeout() -> float:
    from app.core.config import get_settings

    return get_settings().database_timeout


SQLITE_POOL = 15
SERVER_POOL = 30
"""Connections an engine keeps open (SQLite file, database server). Each API request thread holds one; a
pool smaller than the number of threads busy at once opened a connection (with its round trips and, for
SQLite, its PRAGMAs) for every request beyond it and closed it after (measured in bench/api_load.py: about a
sixth of a GET's time on SQLite). The largest number is the same as SQLAlchemy's default overflow gave."""


def make_engine(url: str, timeout: float | None = None) -> Engine:
    """An engine whose waits are bounded by ``timeout`` seconds (default ``TETHERNET_DATABASE_TIMEOUT``)."""
    timeout = timeout if timeout is not None else _timeout()
    if url.startswith("sqlite"):
        busy_ms = int(timeout * 1000)
        pool = {} if ":memory:" in url or url.rstrip("/") in ("sqlite:", "sqlite+pysqlite:") else {
            "pool_size": SQLITE_POOL, "max_overflow": 0}
        engine = create_engine(url, connect_args={"timeout": timeout, "check_same_thread": False}, **pool)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection, _record):  # pragma: no cover - trivial
            cursor = dbapi_connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute(f"PRAGMA busy_timeout={busy_ms}")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.close()

        return engine
    if url.startswith("postgresql+psycopg"):
        engine = create_engine(
            url,
            pool_pre_ping=True,
            pool_size=SERVER_POOL,
            max_overflow=0,
            pool_timeout=timeout,
            connect_args={
                "connect_timeout": max(2, int(round(timeout))),
                "keepalives": 1,
                "keepalives_idle": max(1, int(timeout)),
                "keepalives_interval": 1,
                "keepalives_count": 3,
                "tcp_user_timeout": int(timeout * 1000),
                "options": f"-c statement_timeout={int(timeout * 1000)}",
            },
        )

        @event.listens_for(engine, "do_connect")
        def _bounded(_dialect, _record, cargs, cparams):
            connection = BoundedConnection.connect(*cargs, **cparams)
            connection.round_trip_timeout = timeout + 1.0  # the server's statement_timeout answers first
            return connection

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=SERVER_POOL, max_overflow=0, pool_timeout=timeout)


def _bounded_connection_class():
    import psycopg
    from psycopg import errors

    class _BoundedConnection(psycopg.Connection):
        """A psycopg connection that gives up on any round trip (statement, commit, ping) after
        ``round_trip_timeout`` seconds and closes itself (SQLAlchemy then discards it)."""

        round_trip_timeout: float = 10.0

        def wait(self, gen, interval=0.1, timeout=None):
            try:
                return super().wait(gen, interval=interval, timeout=timeout or self.round_trip_timeout)
            except errors._WaitTimeout as error:
                self.pgconn.finish()
                raise psycopg.OperationalError(
                    f"the database did not answer within {self.round_trip_timeout:g} s"
                ) from error

    return _BoundedConnection


class _LazyBounded:
    """psycopg is imported only when a PostgreSQL engine is made."""

    _cls = None

    def connect(self, *args, **kwargs):
        if self._cls is None:
            type(self)._cls = _bounded_connection_class()
        return self._cls.connect(*args, **kwargs)


BoundedConnection = _LazyBounded()


_ENGINES: dict[str, Engine] = {}


def engine_for(url: str) -> Engine:
    """One engine per URL and process."""
    engine = _ENGINES.get(url)
    if engine is None:
        engine = _ENGINES[url] = make_engine(url)
    return engine


def forget_engines_after_fork() -> None:
    """In a forked child: drop the parent's pooled connections without closing them under the parent."""
    for engine in _ENGINES.values():
        engine.dispose(close=False)
    _ENGINES.clear()


_WRITE_LOCKS: dict[str, threading.Lock] = {}


def write_lock(url: str) -> AbstractContextManager:
    """A per-process lock for writers of a SQLite file (the API's request threads): SQLite admits one
    writer at a time and makes the others sleep and retry, which under many concurrent requests wastes
    far more time than waiting in line. Other databases get no lock."""
    if not url.startswith("sqlite"):
        return nullcontext()
    return _WRITE_LOCKS.setdefault(url, threading.Lock())


def session_factory(url: str) -> sessionmaker[Session]:
    return sessionmaker(bind=engine_for(url), expire_on_commit=False)


@contextmanager
def session_scope(url: str) -> Iterator[Session]:
    """A session committed on success and rolled back on error."""
    session = session_factory(url)()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()
