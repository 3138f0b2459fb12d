"""Switching a SQLite file to WAL journaling when several processes open it at once.

Changing the journal mode takes the file's exclusive lock. Two connections that both hold a shared lock and
ask for it deadlock, and SQLite answers one of them "database is locked" at once instead of waiting out its
busy timeout; processes opening a new file together (two test processes importing the worker's Celery app, an
API and a worker on a file no ``db upgrade`` made) hit it. The loser retries until the deadline; once the file
is in WAL the statement takes no exclusive lock, so the retry returns at once.
"""

from __future__ import annotations

import random
import sqlite3
import time

RETRY_PAUSE = 0.02
"""Longest pause between two tries, drawn at random so that the processes do not retry in step [s]."""


def contended(error: BaseException) -> bool:
    """Whether a sqlite3 error says that another connection holds a lock the statement needs."""
    text = str(error)
    return "locked" in text or "busy" in text


def enable_wal(connection, timeout: float) -> None:
    """``PRAGMA journal_mode=WAL`` on ``connection`` (a DB-API connection or cursor of sqlite3), retried while
    the file is locked, for up to ``timeout`` seconds [s]; a lock held longer raises the last error."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            connection.execute("PRAGMA journal_mode=WAL")
            return
        except sqlite3.OperationalError as error:
            if not contended(error) or time.monotonic() >= deadline:
                raise
            time.sleep(random.uniform(0.0, RETRY_PAUSE))
