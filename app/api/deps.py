"""Dependencies shared by the routes: settings and a database session per request."""

from __future__ import annotations

import asyncio
import weakref
from collections.abc import AsyncIterator
from typing import Annotated

import anyio
from fastapi import Depends, Request, Response
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.db.session import session_factory


async def get_settings_dep(request: Request) -> Settings:
    """The app's settings. A coroutine, so that FastAPI calls it on the event loop: a plain function dependency
    costs every request a trip through the thread pool (FastAPI runs each one there), for an attribute read."""
    return request.app.state.settings


CLOSING_THREADS = 8
_CLOSERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _closers() -> anyio.CapacityLimiter:
    """The closing threads' limiter of the running event loop (a limiter belongs to one loop)."""
    loop = asyncio.get_running_loop()
    limiter = _CLOSERS.get(loop)
    if limiter is None:
        limiter = _CLOSERS[loop] = anyio.CapacityLimiter(CLOSING_THREADS)
    return limiter


async def get_session(request: Request) -> AsyncIterator[Session]:
    """A session for one request. Making one does no I/O, so it is made on the event loop; a plain
    generator would cost a trip through the thread pool to enter and another to leave (measured in
    bench/api_load.py). Closing goes to a thread only when the session still holds a connection (its
    rollback is a round trip that must not block the loop), with threads of its own: in the request
    threads' line it would wait behind every queued request while holding its connection."""
    session = session_factory(request.app.state.settings.resolved_database_url)()
    try:
        yield session
    finally:
        if session.in_transaction():
            await anyio.to_thread.run_sync(session.close, limiter=_closers())
        else:
            session.close()


def answered(session: Session, response: Response) -> Response:
    """``response``, built from what the route read: the session is closed here, in the route's own thread,
    so that :func:`get_session` finds it holding no connection and closes it on the event loop. Closed after
    the route, its transaction's rollback (a round trip) took a trip through the thread pool of its own after
    every read (tests/service/test_thread_trips.py)."""
    session.close()
    return response


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
SessionDep = Annotated[Session, Depends(get_session)]
