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
