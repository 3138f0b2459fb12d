"""Dependencies shared by the routes: settings and a database session per request."""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from app.core.config import Settings
from app.db.session import session_factory


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


async def get_session(request: Request) -> AsyncIterator[Session]:
    """A session for one request. Making one does no I/O, so it is made on the event loop; a plain
    generator would cost a trip through the thread pool to enter and another to leave (measured in
    bench/api_load.py). Closing goes to the thread pool only when the session still holds a connection
    (its rollback is a round trip that must not block the loop)."""
    session = session_factory(request.app.state.settings.resolved_database_url)()
    try:
        yield session
    finally:
        if session.in_transaction():
            await run_in_threadpool(session.close)
        else:
            session.close()


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
SessionDep = Annotated[Session, Depends(get_session)]
