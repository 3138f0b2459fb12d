"""Reads of one statement for the routes and the access check (the read of one run, an API key's look-up): on
the event loop where the database is a local SQLite file, in a thread otherwise.

A trip through the thread pool costs more than such a read. The GET of one run on the embedded default (one API
process, h2load with 6 connections, 10,000 requests, three rounds alternating): 1.14-1.37 ms of the API's CPU per
GET with the read in a thread, 0.47-0.63 ms with it on the loop (twenty-second session). A read of a SQLite file
in WAL mode waits for no writer, so the loop's takes no lock wait; where SQLite says "locked" anyway (a
connection recovering the WAL, a checkpoint that truncates it) it answers at once on the loop's engine (busy
timeout 0) and the read goes to a thread, whose engine waits up to ``TETHERNET_DATABASE_TIMEOUT``. A database
server's round trips stay off the loop: a frozen server would stop every request of the process.

An asynchronous driver for a server, measured and not taken (twenty-third session; psycopg 3.3 through
SQLAlchemy's asyncio engine against this module's thread, ``SELECT 1`` on the local PostgreSQL, in one process on
uvloop, 3,000 reads 6 at a time, medians of 5 rounds alternating): 362-405 us of the process's CPU per read in a
thread, 249 us on the asyncio engine, 183 us for the sync engine on the loop (which a frozen server would stop).
The 110-155 us it saves is about a tenth of a GET's CPU on PostgreSQL (1.2 ms), against an engine and pool per
event loop and round trips bounded anew for asyncio (``BoundedConnection`` bounds the sync driver's).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from sqlalchemy import Connection
from sqlalchemy.exc import OperationalError
from starlette.concurrency import run_in_threadpool

from app.core.sqlite_wal import contended
from app.db.session import loop_engine_for, statement_connection

T = TypeVar("T")


def read_in_thread(url: str, read: Callable[[Connection], T]) -> T:
    """``read(connection)`` on the calling thread, on the engine that waits for locks and servers
    (:func:`app.db.session.statement_connection`): what :func:`read_once` sends to a thread, and what a caller
    outside the event loop (the start-up check of whether a key exists) calls directly."""
    with statement_connection(url) as connection:
        return read(connection)


async def read_once(url: str, read: Callable[[Connection], T]) -> T:
    """``read(connection)``, one statement on a pooled connection outside any session: on the event loop for a
    SQLite file that answers without a lock wait, else in a thread (:func:`read_in_thread`)."""
    engine = loop_engine_for(url)
    if engine is not None:
        try:
            with engine.connect() as connection:
                return read(connection)
        except OperationalError as error:
            if not contended(error.orig):
                raise
    return await run_in_threadpool(read_in_thread, url, read)
