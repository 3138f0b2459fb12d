"""Engines and sessions. SQLite gets WAL journaling and a busy timeout so that the API and the worker
processes can write the same file."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 30_000


def make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000, "check_same_thread": False})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection, _record):  # pragma: no cover - trivial
            cursor = dbapi_connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.close()

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20)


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
