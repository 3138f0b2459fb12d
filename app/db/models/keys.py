"""The ``api_keys`` table: one row per API key. The key itself is never stored: ``key_hash`` is the
SHA-256 of the token (a 256-bit random secret, so a fast hash suffices; nothing to brute-force), shown
once when the key is made. ``prefix`` (the first characters of the token) lets people tell keys apart.

Every simulation and campaign carries the ``team`` of the key that submitted it (``simulations.team``,
``campaigns.team``; NULL when submitted to an open service); a key sees only its team's rows.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, String
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import Base
from app.db.models.columns import UTCDateTime, utcnow


class ApiKey(Base):
    __tablename__ = "api_keys"

    id: Mapped[str] = mapped_column(String(16), primary_key=True, doc="Public id, for listing and revoking")
    team: Mapped[str] = mapped_column(String(100), index=True, doc="The team whose work the key sees")
    admin: Mapped[bool] = mapped_column(Boolean, default=False, doc="May create, list and revoke keys")
    key_hash: Mapped[str] = mapped_column(String(64), unique=True, doc="SHA-256 of the token, hex")
    prefix: Mapped[str] = mapped_column(String(16), doc="First characters of the token, to recognise it")
    note: Mapped[str | None] = mapped_column(String(200), doc="Free text: who holds the key, what for")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), index=True)
