"""The reads of one statement that the API makes on its event loop (app.api.reads): on a SQLite file only, and
never waiting there for a lock: a locked file sends the read to a thread, which waits, while the loop goes on.
The coroutines run in a thread of their own (``run_coroutine``): a browser test before them in the same process
leaves Playwright's loop running in the main thread."""

from __future__ import annotations

import sqlite3
import threading
import time

import anyio
from sqlalchemy import text

from app.api.reads import read_once
from app.db.session import loop_engine_for
from tests.conftest import run_coroutine

HELD = 0.6
"""How long the other connection holds the file's exclusive lock [s]."""


def _one(connection):
    return connection.execute(text("SELECT value FROM t")).scalar_one()


def test_a_locked_file_is_read_in_a_thread_and_the_loop_goes_on(tmp_path, trips):
    path = tmp_path / "locked.sqlite"
    url = f"sqlite:///{path}"
    setup = sqlite3.connect(path)
    setup.execute("PRAGMA journal_mode=WAL")
    setup.execute("CREATE TABLE t (value INTEGER)")
    setup.execute("INSERT INTO t VALUES (7)")
    setup.commit()
    setup.close()

    async def unlocked() -> None:
        assert await read_once(url, _one) == 7
        assert trips == [], "an unlocked file is read on the loop"

    run_coroutine(unlocked())

    # An exclusive lock (locking_mode EXCLUSIVE and a write: readers of a WAL file then get SQLITE_BUSY), which
    # another open connection would prevent: the loop's is closed first, and opened again by the read.
    loop_engine_for(url).dispose()
    locked, released = threading.Event(), threading.Event()

    def hold() -> None:
        holder = sqlite3.connect(path, check_same_thread=False)
        holder.execute("PRAGMA locking_mode=EXCLUSIVE")
        holder.execute("UPDATE t SET value = 8")
        holder.commit()
        locked.set()
        time.sleep(HELD)
        holder.close()
        released.set()

    async def while_locked() -> tuple[int, int, float]:
        ticks = 0

        async def tick() -> None:
            nonlocal ticks
            while not released.is_set():
                ticks += 1
                await anyio.sleep(0.01)

        async with anyio.create_task_group() as group:
            group.start_soon(tick)
            began = time.monotonic()
            value = await read_once(url, _one)
            waited = time.monotonic() - began
        return value, ticks, waited

    holder = threading.Thread(target=hold)
    holder.start()
    assert locked.wait(5)
    trips.clear()
    value, ticks, waited = run_coroutine(while_locked())
    holder.join()
    assert value == 8  # read once the lock was released, by the thread's engine (which waits for it)
    assert trips == ["read_in_thread"], trips
    assert waited > HELD / 3, waited
    assert ticks >= 10, f"the loop ran {ticks} times in the {waited:.2f} s it waited: it was blocked"


def test_neither_a_server_nor_an_in_memory_database_is_read_on_the_loop():
    """A frozen server answers no round trip: on the loop it would stop every request of the process."""
    assert loop_engine_for("postgresql+psycopg://user@127.0.0.1:5432/db") is None
    assert loop_engine_for("sqlite://") is None and loop_engine_for("sqlite:///:memory:") is None
