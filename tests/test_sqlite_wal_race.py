"""Processes opening a new SQLite file at once all get it in WAL mode, none a "database is locked".

The defect: on a fresh checkout ``make test-fast`` failed at collection (``sqlite3.OperationalError: database is
locked`` in ``app.core.broker._use_wal``, collecting tests/service/test_campaign_batch.py), because its two
test processes imported the worker's Celery app together and both switched the new broker file to WAL. Changing
the journal mode takes the file's exclusive lock; two connections that both hold a shared lock and ask for it
deadlock, and SQLite answers one of them "busy" at once, without waiting out the busy timeout. Measured with
four processes released together on a new file: 1 to 13 of 20 trials had a failure; this test (8 processes, 25
trials) failed on 6 of its 8 cases in four runs before the fix (app.core.sqlite_wal), none after. The same
holds for the results database (``app.db.session.make_engine`` switches every new connection to WAL):
``tethernet up`` or ``serve --workers 2`` on a new file without ``db upgrade`` first.
"""

from __future__ import annotations

import multiprocessing
import sqlite3

import pytest
from sqlalchemy import text

from app.core import broker
from app.db.session import make_engine

# Imported here, so that the forked processes start with them loaded and reach the barrier together.
PROCESSES = 8
TRIALS = 25


def _open_broker(path, barrier, answers):
    barrier.wait()
    try:
        broker._use_wal(f"sqla+sqlite:///{path}")
        answers.put("ok")
    except Exception as error:  # noqa: BLE001 - the answer is what the test checks
        answers.put(repr(error))


def _open_results(path, barrier, answers):
    engine = make_engine(f"sqlite:///{path}", timeout=10.0)
    barrier.wait()
    try:
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
        answers.put("ok")
    except Exception as error:  # noqa: BLE001
        answers.put(repr(error))
    finally:
        engine.dispose()


@pytest.mark.parametrize("opener", [_open_broker, _open_results], ids=["broker", "results"])
def test_processes_opening_a_new_file_together_all_succeed(tmp_path, opener):
    context = multiprocessing.get_context("fork")
    for trial in range(TRIALS):
        path = tmp_path / f"trial-{trial}" / "db.sqlite"
        path.parent.mkdir()
        barrier, answers = context.Barrier(PROCESSES), context.Queue()
        processes = [context.Process(target=opener, args=(str(path), barrier, answers)) for _ in range(PROCESSES)]
        for process in processes:
            process.start()
        for process in processes:
            process.join(60)
        got = [answers.get(timeout=5) for _ in processes]
        assert got == ["ok"] * PROCESSES, (trial, got)
        with sqlite3.connect(path) as connection:
            assert connection.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
