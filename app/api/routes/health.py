"""``/v1/health``: can the service reach its database and its broker, are workers alive to run what is
queued? ``/v1/health/ready``: can this API process take and answer requests (its database and broker
answer), whatever the workers do: the API container's healthcheck, so that a stopped worker fleet does not
mark a working API unhealthy. Each part says whether it is ok, with a short reason (never a driver's
message, which names hosts and ports). Every check is bounded by the database and broker timeouts."""

from __future__ import annotations

from datetime import timedelta

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import func, select, text

from app.api.deps import SettingsDep
from app.api.schemas import HealthPart, HealthQueue, HealthResponse, HealthWorkers, ReadinessResponse
from app.core.config import Settings
from app.db.models import Simulation, WorkerRow, utcnow
from app.db.session import engine_for, session_factory
from app.db.statuses import SimulationStatus
from app.services import queue

router = APIRouter(prefix="/health", tags=["health"])


def _database(url: str) -> tuple[bool, str]:
    try:
        with engine_for(url).connect() as connection:
            connection.execute(text("SELECT 1"))
        return True, "ok"
    except Exception as error:  # noqa: BLE001 - reported
        return False, queue.describe_error(error)


def _work(settings: Settings) -> tuple[HealthWorkers, HealthQueue]:
    session = session_factory(settings.resolved_database_url)()
    try:
        now = utcnow()
        live, processes = session.execute(
            select(func.count(), func.coalesce(func.sum(WorkerRow.concurrency), 0)).where(
                WorkerRow.heartbeat_at > now - timedelta(seconds=settings.lease_seconds)
            )
        ).one()
        queued, oldest = session.execute(
            select(func.count(), func.min(Simulation.created_at))
            .where(Simulation.status == SimulationStatus.queued.value)
        ).one()
    finally:
        session.close()
    if oldest is not None and oldest.tzinfo is None:
        from datetime import UTC

        oldest = oldest.replace(tzinfo=UTC)
    age = (now - oldest).total_seconds() if oldest is not None else None
    workers_ok = live > 0 or queued == 0
    workers = HealthWorkers(
        ok=workers_ok,
        live=live,
        processes=processes,
        detail="ok" if live else ("no live worker: queued jobs cannot run" if queued else "no live worker"),
    )
    state = HealthQueue(ok=workers_ok, queued=queued, oldest_queued_age=age,
                       detail="ok" if workers_ok else "jobs are queued and no worker is alive")
    return workers, state


def _reachable(settings: Settings) -> tuple[HealthPart, HealthPart]:
    """The database's and the broker's parts."""
    db_ok, db_detail = _database(settings.resolved_database_url)
    broker_ok, broker_detail = queue.broker_reachable(settings)
    return HealthPart(ok=db_ok, detail=db_detail), HealthPart(ok=broker_ok, detail=broker_detail)


def _answer(body: ReadinessResponse) -> JSONResponse:
    return JSONResponse(body.model_dump(mode="json"), status_code=200 if body.status == "ok" else 503)


def _mode(settings: Settings) -> str:
    return "embedded" if settings.embedded else "distributed"


@router.get(
    "",
    response_model=HealthResponse,
    operation_id="health-get",
    summary="Database, broker and workers",
    responses={503: {"model": HealthResponse,
                     "description": "Degraded: a part is down, or jobs are queued and no worker is alive"}},
)
def health(settings: SettingsDep):
    """200 when the database and the broker answer and, if jobs are queued, a worker is alive; 503
    otherwise. Each part says why."""
    database, broker = _reachable(settings)
    workers = state = None
    if database.ok:
        try:
            workers, state = _work(settings)
        except Exception as error:  # noqa: BLE001 - e.g. not migrated yet
            database = HealthPart(ok=False, detail=queue.describe_error(error))
    ok = database.ok and broker.ok and (workers is None or workers.ok)
    return _answer(HealthResponse(status="ok" if ok else "degraded", mode=_mode(settings), database=database,
                                  broker=broker, workers=workers, queue=state))


@router.get(
    "/ready",
    response_model=ReadinessResponse,
    operation_id="health-ready",
    summary="Can this API process take requests",
    responses={503: {"model": ReadinessResponse, "description": "The database or the broker does not answer"}},
)
def ready(settings: SettingsDep):
    """200 when the database and the broker answer, so that a submitted job is stored and queued; 503
    otherwise. Workers are not consulted (``/v1/health`` says whether queued jobs have one)."""
    database, broker = _reachable(settings)
    ok = database.ok and broker.ok
    return _answer(ReadinessResponse(status="ok" if ok else "degraded", mode=_mode(settings), database=database,
                                     broker=broker))
