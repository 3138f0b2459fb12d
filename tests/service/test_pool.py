"""The database pool keeps the connections that concurrent requests used: a burst of requests beyond the
pool's first few connections must not open (and, for SQLite, set up with its PRAGMAs) a new connection for
each request after it (bench/api_load.py measured that as a sixth of a GET's time)."""

from __future__ import annotations

import pytest
from sqlalchemy import event, text

from app.db.session import make_engine

BURST = 12
"""Connections held at once, as by that many request threads."""


def _connects_over_two_bursts(url: str) -> int:
    engine = make_engine(url, timeout=5.0)
    opened = []
    event.listen(engine, "connect", lambda *_args: opened.append(1))
    try:
        for _burst in range(2):
            held = [engine.connect() for _ in range(BURST)]
            for connection in held:
                connection.execute(text("SELECT 1"))
            for connection in held:
                connection.close()
        return len(opened)
    finally:
        engine.dispose()


def test_sqlite_pool_keeps_a_burst_of_connections(tmp_path):
    assert _connects_over_two_bursts(f"sqlite:///{tmp_path / 'pool.sqlite'}") == BURST


@pytest.mark.integration
def test_postgresql_pool_keeps_a_burst_of_connections(postgres_url):
    assert _connects_over_two_bursts(postgres_url) == BURST


@pytest.mark.integration
def test_a_connection_idle_past_the_ping_delay_is_checked_and_replaced_if_dead(postgres_url):
    """Pooled connections are pinged only after PING_AFTER_IDLE in the pool: one whose server process ended
    meanwhile is replaced at checkout (the request on it succeeds); one used a moment ago is not pinged."""
    import psycopg

    from app.db.session import PING_AFTER_IDLE

    engine = make_engine(postgres_url, timeout=5.0)
    opened = []
    event.listen(engine, "connect", lambda *_args: opened.append(1))
    try:
        with engine.connect() as connection:
            backend = connection.execute(text("SELECT pg_backend_pid()")).scalar_one()
        with engine.connect() as connection:  # a moment later: the same connection, no ping needed
            assert connection.execute(text("SELECT pg_backend_pid()")).scalar_one() == backend
        assert len(opened) == 1
        admin_url = postgres_url.replace("postgresql+psycopg://", "postgresql://", 1)
        with psycopg.connect(admin_url, autocommit=True) as admin:
            admin.execute("SELECT pg_terminate_backend(%s)", (backend,))
        record = engine.pool._pool.queue[0]  # the pooled connection: as if returned before the delay
        record.info["returned_at"] -= PING_AFTER_IDLE + 1.0
        with engine.connect() as connection:
            assert connection.execute(text("SELECT pg_backend_pid()")).scalar_one() != backend
        assert len(opened) == 2
    finally:
        engine.dispose()
