"""``/v1/health``: can the service reach its database and its broker?"""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import text

from app.api.deps import SettingsDep
from app.api.schemas import HealthResponse
from app.db.session import engine_for
from app.services import queue

router = APIRouter(prefix="/health", tags=["health"])


def _database(url: str) -> tuple[bool, str]:
    try:
        with engine_for(url).connect() as connection:
            connection.execute(text("SELECT 1"))
        return True, "ok"
    except Exception as error:  # noqa: BLE001 - reported
        return False, f"{type(error).__name__}: {error}"


@router.get(
    "",
    response_model=HealthResponse,
    operation_id="health-get",
    summary="Database and broker reachability",
    responses={503: {"model": HealthResponse, "description": "Degraded: a part cannot be reached"}},
)
def health(settings: SettingsDep):
    """200 when both the database and the broker answer, 503 otherwise; each part says why."""
    db_ok, db_detail = _database(settings.resolved_database_url)
    broker_ok, broker_detail = queue.broker_reachable(settings)
    body = {
        "status": "ok" if db_ok and broker_ok else "degraded",
        "mode": "embedded" if settings.embedded else "distributed",
        "database": {"ok": db_ok, "detail": db_detail},
        "broker": {"ok": broker_ok, "detail": broker_detail},
    }
    return JSONResponse(body, status_code=200 if db_ok and broker_ok else 503)
