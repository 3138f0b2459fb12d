"""The FastAPI application: ``create_app()``; ``tethernet serve`` runs ``create_served_app`` (``uvicorn --factory``)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio.to_thread
from fastapi import APIRouter, FastAPI

from app import dashboard
from app.api import docs, heap, openapi
from app.api.guard import RequestGuard
from app.api.head import HeadAsGet
from app.api.headers import SecurityHeaders
from app.api.hosts import HostCheck
from app.api.routes import campaigns, estimates, health, keys, materials, simulations
from app.core import errors
from app.core.config import Settings, get_settings
from app.services import limits

API_PREFIX = "/v1"


def create_served_app() -> FastAPI:
    """The app ``tethernet serve`` runs in each of its processes (``uvicorn --factory``)."""
    return create_app(served=True)


def api_router() -> APIRouter:
    """All ``/v1`` routes; a new resource (e.g. campaigns) adds one ``include_router`` line here."""
    router = APIRouter(prefix=API_PREFIX)
    router.include_router(simulations.router)
    router.include_router(materials.router)
    router.include_router(campaigns.router)
    router.include_router(estimates.router)
    router.include_router(health.router)
    router.include_router(keys.router)
    return router


class _Service(FastAPI):
    """The app with the security headers and the Host check outside Starlette's server-error layer, so
    that a 500 and a refused Host carry the headers too (middleware added with ``add_middleware`` sits
    inside that layer). Outermost first: headers, Host check, server errors, HEAD as GET, request guard,
    routes."""

    def build_middleware_stack(self):
        stack = super().build_middleware_stack()
        return SecurityHeaders(HostCheck(stack, self.state.settings.allowed_hosts))


@asynccontextmanager
async def _request_threads(app: FastAPI) -> AsyncIterator[None]:
    """The event loop's thread pool (plain ``def`` routes and dependencies) sized to ``TETHERNET_API_THREADS``.
    anyio's default of 40 let as many requests take the interpreter lock in turn: the GET of one run with 100
    connections at once on PostgreSQL + Redis (2 API processes, wrk, 6 rounds in two commands, alternating)
    832-1,144/s at 1.44-1.96 ms of API CPU each, with 4 threads 1,155-1,442/s at 1.21-1.51 ms, with 8
    1,264-1,299/s at 1.33-1.36 ms (2 and 12 threads within the same noise; fifteenth session). The default is 8,
    not 4: each thread is held for the whole of a plain route, so a few slow ones (exports, long pages) would
    hold up every other request behind them."""
    anyio.to_thread.current_default_thread_limiter().total_tokens = app.state.settings.api_threads
    if app.state.served:
        heap.settle()
    yield


def create_app(settings: Settings | None = None, served: bool = False) -> FastAPI:
    """The app on ``settings`` (the environment's by default). ``served``: this process serves it and nothing
    else, so its start-up heap is settled (:mod:`app.api.heap`); the tests' apps are not."""
    settings = settings or get_settings()
    app = _Service(
        title="tethernet",
        version="1",
        summary="Deployment dynamics of a space tethered net: submit scenarios, read metrics",
        description="Scenarios are validated here and run by workers; results are stored in SQL. "
        "Errors are problem+json (RFC 9457) naming the offending field. Units are SI.",
        docs_url=None,  # app.api.docs serves /docs and /redoc from vendored assets
        redoc_url=None,
        openapi_url="/openapi.json",
        generate_unique_id_function=openapi.operation_id,
        lifespan=_request_threads,
    )
    app.state.settings = settings
    app.state.served = served
    errors.install(app, explain=lambda items: limits.explain_bounds(items, settings))

    app.add_middleware(RequestGuard, max_bytes=settings.max_request_bytes)
    app.add_middleware(HeadAsGet)  # outermost: a HEAD is guarded and routed as its GET

    app.include_router(api_router())
    app.include_router(docs.router)
    openapi.install(app, settings)
    dashboard.install(app)  # pages at / and /dashboard/, static files at /dashboard/static
    return app
