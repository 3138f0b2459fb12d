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
import time
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext

from sqlalchemy import Connection, Engine, create_engine, event, exc
from sqlalchemy.orm import Session, sessionmaker

from app.core.sqlite_wal import enable_wal


def _timeout() -> float:
    from app.core.config import get_settings

    return get_settings().database_timeout


PING_AFTER_IDLE = 1.0
"""A pooled server connection is pinged before use only when it sat idle in the pool longer than this [s].
SQLAlchemy's ``pool_pre_ping`` pings on every checkout: a round trip per request, about 55 us of the API's
CPU (psycopg's ``SELECT 1`` here) and some of the database server's. A connection returned less than a second
ago was working then; should the server have restarted meanwhile, the first request on it fails, SQLAlchemy
invalidates the pool's older connections at once, and the ones after it reconnect."""

SQLITE_POOL = 15
SERVER_POOL = 15
"""Connections an engine keeps open (SQLite file, database server), and the most it opens. Each API request
thread holds one while it works; a pool that closed the ones beyond its first few opened a connection (with
its round trips and, for SQLite, its PRAGMAs) for every request beyond them (measured in bench/api_load.py:
about a sixth of a GET's time on SQLite). Beyond 15 at once a request waits for one (up to
``TETHERNET_DATABASE_TIMEOUT``): on two cores more connections add no throughput, and 30 per process made
``tethernet serve --workers 2`` of two installations (bench/api_load.py) pass PostgreSQL's default limit of
100 connections ("too many clients")."""


def in_memory(url: str) -> bool:
    """Whether ``url`` is an in-memory SQLite database (each connection its own)."""
    return ":memory:" in url or url.rstrip("/") in ("sqlite:", "sqlite+pysqlite:")


def make_engine(url: str, timeout: float | None = None) -> Engine:
    """An engine whose waits are bounded by ``timeout`` seconds (default ``TETHERNET_DATABASE_TIMEOUT``)."""
    timeout = timeout if timeout is not None else _timeout()
    if url.startswith("sqlite"):
        busy_ms = int(timeout * 1000)
        pool = {} if in_memory(url) else {"pool_size": SQLITE_POOL, "max_overflow": 0}
        engine = create_engine(url, connect_args={"timeout": timeout, "check_same_thread": False}, **pool)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection, _record):  # pragma: no cover - trivial
            cursor = dbapi_connection.cursor()
            enable_wal(cursor, timeout)
            cursor.execute(f"PRAGMA busy_timeout={busy_ms}")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.close()

        return engine
    if url.startswith("postgresql+psycopg"):
        engine = create_engine(
            url,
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

        return _ping_when_idle(engine)
    return _ping_when_idle(create_engine(url, pool_size=SERVER_POOL, max_overflow=0, pool_timeout=timeout))


def _ping_when_idle(engine: Engine, idle: float = PING_AFTER_IDLE) -> Engine:
    """Ping a connection at checkout if it was checked in more than ``idle`` seconds ago (see
    :data:`PING_AFTER_IDLE`); a dead one is replaced by a new connection (the pool retries the checkout)."""
    dialect = engine.dialect

    @event.listens_for(engine, "checkin")
    def _returned(_dbapi_connection, record):
        if record is not None:
            record.info["returned_at"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _checked_out(dbapi_connection, record, _proxy):
        returned = record.info.get("returned_at")
        if returned is None or time.monotonic() - returned <= idle:
            return  # just connected, or in use a moment ago
        try:
            alive = dialect.do_ping(dbapi_connection)
        except dialect.loaded_dbapi.Error as error:
            if dialect.is_disconnect(error, dbapi_connection, None):
                raise exc.DisconnectionError() from error
            raise
        if not alive:
            raise exc.DisconnectionError()

    return engine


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


_LOOP_ENGINES: dict[str, Engine] = {}


def loop_engine_for(url: str) -> Engine | None:
    """For a SQLite file: the engine of the reads an API process makes on its event loop (:mod:`app.api.reads`),
    which never waits for a lock (busy timeout 0: SQLite answers "locked" at once and the read goes to a thread,
    whose engine waits). The loop makes one read at a time, so it holds one connection. None for an in-memory
    database and for a database server, whose round trips must not stop the loop (a frozen server answers none)."""
    if not url.startswith("sqlite") or in_memory(url):
        return None
    engine = _LOOP_ENGINES.get(url)
    if engine is None:
        engine = _LOOP_ENGINES[url] = make_engine(url, timeout=0.0)
    return engine


def forget_engines_after_fork() -> None:
    """In a forked child: drop the parent's pooled connections without closing them under the parent."""
    for engine in (*_ENGINES.values(), *_LOOP_ENGINES.values()):
        engine.dispose(close=False)
    _ENGINES.clear()
    _LOOP_ENGINES.clear()


_WRITE_LOCKS: dict[str, threading.Lock] = {}


def write_lock(url: str) -> AbstractContextManager:
    """A per-process lock for writers of a SQLite file (the API's request threads): SQLite admits one
    writer at a time and makes the others sleep and retry, which under many concurrent requests wastes
    far more time than waiting in line. Other databases get no lock."""
    if not url.startswith("sqlite"):
        return nullcontext()
    return _WRITE_LOCKS.setdefault(url, threading.Lock())


_MAKERS: dict[str, sessionmaker[Session]] = {}


def session_factory(url: str) -> sessionmaker[Session]:
    """One session maker per URL and engine (made anew when the engine is, e.g. after a fork): one made per
    request was about 1 % of the API's samples under load (py-spy)."""
    engine = engine_for(url)
    maker = _MAKERS.get(url)
    if maker is None or maker.kw["bind"] is not engine:
        maker = _MAKERS[url] = sessionmaker(bind=engine, expire_on_commit=False)
    return maker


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


def single_statements(session: Session) -> Session:
    """Let each statement of ``session`` commit on its own on a database server, for a request whose work
    is one statement (a submission without an ``Idempotency-Key``): no ``BEGIN`` before it and no ``COMMIT``
    or ``ROLLBACK`` after, two round trips of three (measured in bench/api_load.py). One statement is atomic
    and sees one snapshot either way. Left as it is when the session already began and on SQLite (whose
    driver opens no transaction for a ``SELECT``, and whose writers queue behind :func:`write_lock`)."""
    if not session.in_transaction() and session.get_bind().dialect.name != "sqlite":
        session.connection(execution_options={"isolation_level": "AUTOCOMMIT"})
    return session


@contextmanager
def statement_connection(url: str) -> Iterator[Connection]:
    """A pooled connection for reads of one statement each, outside any session (the API key's look-up, the
    read of one run): on a database server each statement commits on its own, with no ``BEGIN`` before it
    and no ``ROLLBACK`` when the connection goes back to the pool, and without the ORM session's
    bookkeeping. Measured on PostgreSQL (in process, CPU per call): the existence of an active key 410 ->
    250 us, the read of one run 470 -> 300 us (bench/api_load.py, fifteenth session)."""
    engine = engine_for(url)
    with engine.connect() as connection:
        if engine.dialect.name != "sqlite":
            connection = connection.execution_options(isolation_level="AUTOCOMMIT")
        yield connection
