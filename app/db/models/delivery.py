"""Tables of job delivery: ``workers`` (one row per worker process, its heartbeat) and
``idempotency_keys`` (the first answer to a POST that carried an ``Idempotency-Key`` header).

A worker is live while its ``heartbeat_at`` is younger than ``TETHERNET_LEASE_SECONDS``; ``/v1/health``
counts them. A dashboard reading SQL can list them with ``SELECT name, heartbeat_at FROM workers``.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import Base
from app.db.models.columns import UTCDateTime, utcnow


class WorkerRow(Base):
    __tablename__ = "workers"

    name: Mapped[str] = mapped_column(String(255), primary_key=True, doc="Celery node name and host:pid")
    pid: Mapped[int] = mapped_column(Integer, doc="Process id of the worker's main process")
    pool: Mapped[str] = mapped_column(String(32), doc="Celery pool type (prefork, solo, threads)")
    concurrency: Mapped[int] = mapped_column(Integer, doc="Pool processes [-]")
    started_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    heartbeat_at: Mapped[datetime] = mapped_column(UTCDateTime(), index=True, default=utcnow)


class IdempotencyKey(Base):
    __tablename__ = "idempotency_keys"

    scope: Mapped[str] = mapped_column(String(32), primary_key=True, doc="The route: simulations or campaigns")
    key: Mapped[str] = mapped_column(String(255), primary_key=True, doc="The client's Idempotency-Key header")
    request_hash: Mapped[str] = mapped_column(String(64), doc="SHA-256 of the validated request body")
    status_code: Mapped[int] = mapped_column(Integer, doc="HTTP status of the first answer")
    response: Mapped[dict[str, Any]] = mapped_column(JSON, doc="Body of the first answer")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), index=True, default=utcnow)
