"""Fixtures for the service tests: a fresh PostgreSQL database and a private Redis queue per run."""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import anyio.to_thread
import pytest

PG_ADMIN_URL = os.environ.get("TETHERNET_TEST_PG_ADMIN", "postgresql://postgres@127.0.0.1:5432/test")
"""A database on the test server to connect to while creating and dropping the per-run database."""
REDIS_URL = os.environ.get("TETHERNET_TEST_REDIS", "redis://127.0.0.1:6379/13")
"""Redis database for the tests' queues; only keys naming this run's queue are deleted afterwards."""

DATABASES = ["sqlite", pytest.param("postgresql", marks=pytest.mark.integration)]
"""Parameters of a fixture that runs its tests on both databases: the PostgreSQL case needs the server, so it is
an integration test and stays out of ``make test-fast`` (``tests/conftest.py`` refuses one that is not)."""


@contextmanager
def postgres_database() -> Iterator[str]:
    """URL of a database created for this use (``tethernet_test_<random>``), dropped afterwards."""
    import psycopg

    name = f"tethernet_test_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    base = PG_ADMIN_URL.rsplit("/", 1)[0].replace("postgresql://", "postgresql+psycopg://", 1)
    try:
        yield f"{base}/{name}"
    finally:
        from app.db.session import _ENGINES

        for url in [u for u in _ENGINES if name in u]:
            _ENGINES.pop(url).dispose()
        with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture(scope="session")
def postgres_url():
    """A PostgreSQL database for the whole test run (shared by the service stacks)."""
    with postgres_database() as url:
        yield url


@pytest.fixture
def fresh_postgres_url():
    """An empty PostgreSQL database for one test."""
    with postgres_database() as url:
        yield url


@pytest.fixture(scope="session")
def redis_url():
    return REDIS_URL


def forget_redis_queue(url: str, queue: str) -> None:
    """Delete the keys kombu made for ``queue`` (the list and its binding), nothing else."""
    import redis

    client = redis.Redis.from_url(url)
    try:
        for key in client.scan_iter(match=f"*{queue}*"):
            client.delete(key)
        # Messages of this queue left unacknowledged by killed workers (kombu's shared 'unacked' hash).
        for tag, payload in client.hgetall("unacked").items():
            try:
                routing_key = json.loads(payload)[2]
            except (ValueError, IndexError, TypeError):
                continue
            if routing_key == queue:
                client.hdel("unacked", tag)
                client.zrem("unacked_index", tag)
    finally:
        client.close()


def migrated_settings(data_dir, **overrides):
    """Settings of an embedded installation in ``data_dir`` (or on ``database_url``), its schema migrated."""
    from app.core.config import Settings
    from app.db import migrate

    settings = Settings(data_dir=data_dir, **overrides)
    settings.ensure_data_dir()
    migrate.upgrade(settings.resolved_database_url)
    return settings


@pytest.fixture
def session(settings):
    """A session on the database of the module's ``settings`` fixture, closed after the test."""
    from app.db.session import session_factory

    session = session_factory(settings.resolved_database_url)()
    yield session
    session.close()


@pytest.fixture
def trips(monkeypatch):
    """The names of the callables sent to the thread pool (anyio's, which Starlette's and FastAPI's use) on a
    request's behalf (the inner callable of a ``functools.partial``, as Starlette's ``run_in_threadpool`` and
    FastAPI's dependencies send them). The check whether any key exists (``app.api.auth``, once per
    ``KEY_CHECK_INTERVAL``) is made on the event loop on SQLite files and sends nothing there."""
    sent: list[str] = []
    run_sync = anyio.to_thread.run_sync

    async def counting(func, *args, **kwargs):
        inner = getattr(func, "keywords", {}).get("function", getattr(func, "func", func))
        sent.append(getattr(inner, "__name__", repr(inner)))
        return await run_sync(func, *args, **kwargs)

    monkeypatch.setattr(anyio.to_thread, "run_sync", counting)
    return sent


@pytest.fixture
def statements():
    """The SQL statements every engine of this process sends to its database while the test runs (SQLAlchemy's
    ``before_cursor_execute`` on the Engine class), as sent."""
    from sqlalchemy import event
    from sqlalchemy.engine import Engine

    sent: list[str] = []

    def record(connection, cursor, statement, parameters, context, executemany):
        sent.append(statement)

    event.listen(Engine, "before_cursor_execute", record)
    yield sent
    event.remove(Engine, "before_cursor_execute", record)
