"""API keys: made, listed and revoked here (by ``tethernet keys`` and the ``/v1/keys`` routes), and
checked on every request (:mod:`app.api.auth`).

A token is ``tn_`` followed by 43 URL-safe characters (256 random bits). Only its SHA-256 is stored:
with that much entropy a slow password hash would add nothing, and a hash per request stays cheap. The
comparison after the indexed look-up is constant-time.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass

from sqlalchemy import Connection, Row, Select, bindparam, select, true, update
from sqlalchemy.orm import Session

from app.db.models import ApiKey, utcnow

TOKEN_PREFIX = "tn_"
PREFIX_SHOWN = 10
"""Characters of the token kept in clear (``tn_`` and 7 random ones) so that a holder can recognise it."""
TEAM_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")
ENV_ADMIN_TEAM = "admin"
ENV_ADMIN_ID = "env"
"""Team and id of the key given by ``TETHERNET_ADMIN_KEY``."""


@dataclass(frozen=True)
class NewKey:
    """A key just made: ``token`` is shown once and stored nowhere."""

    row: ApiKey
    token: str


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).hexdigest()


def check_team(team: str) -> str:
    if not TEAM_PATTERN.match(team or ""):
        raise ValueError(
            f"team {team!r}: allowed: 1 to 100 letters, digits, '_', '.' or '-', starting with a letter or digit"
        )
    return team


def create(session: Session, team: str, admin: bool = False, note: str | None = None) -> NewKey:
    check_team(team)
    if note is not None and len(note) > 200:
        raise ValueError("note: allowed: at most 200 characters")
    token = TOKEN_PREFIX + secrets.token_urlsafe(32)
    row = ApiKey(
        id=secrets.token_hex(6),
        team=team,
        admin=admin,
        key_hash=hash_token(token),
        prefix=token[:PREFIX_SHOWN],
        note=note,
        created_at=utcnow(),
    )
    session.add(row)
    session.commit()
    return NewKey(row=row, token=token)


def listing(session: Session, include_revoked: bool = False) -> list[ApiKey]:
    statement = select(ApiKey).order_by(ApiKey.team, ApiKey.created_at, ApiKey.id)
    if not include_revoked:
        statement = statement.where(ApiKey.revoked_at.is_(None))
    return list(session.execute(statement).scalars())


def revoke(session: Session, key_id: str) -> ApiKey | None:
    """Revoke a key (kept, with its revocation time, so that it can be listed); None if there is none."""
    row = session.get(ApiKey, key_id)
    if row is None:
        return None
    if row.revoked_at is None:
        session.execute(
            update(ApiKey).where(ApiKey.id == key_id, ApiKey.revoked_at.is_(None)).values(revoked_at=utcnow())
        )
        session.commit()
        session.refresh(row)
    return row


_ANY_ACTIVE = select(ApiKey.id).where(ApiKey.revoked_at.is_(None)).limit(1)
_BY_HASH = select(ApiKey.id, ApiKey.team, ApiKey.admin, ApiKey.key_hash, ApiKey.revoked_at).where(
    ApiKey.key_hash == bindparam("digest")
)
"""Built once (SQLAlchemy computes a statement's cache key once per statement object); the look-up reads the
columns the caller's access needs, so that it runs on a plain connection as in a session."""


def active_exists(db: Session | Connection) -> bool:
    """Whether any key is active, on a session or a connection (:func:`app.db.session.statement_connection`)."""
    return db.execute(_ANY_ACTIVE).first() is not None


def find(db: Session | Connection, token: str) -> Row | None:
    """The active key of this token (``id``, ``team``, ``admin``), or None (unknown or revoked); on a session or
    a connection."""
    digest = hash_token(token)
    row = db.execute(_BY_HASH, {"digest": digest}).first()
    if row is None or not _active(digest, row.key_hash, row.revoked_at):
        return None
    return row


def _active(digest: str, key_hash: str, revoked_at) -> bool:
    """Whether the key found by its hash is the token's (compared in constant time after the indexed look-up) and
    not revoked."""
    return revoked_at is None and hmac.compare_digest(key_hash, digest)


_KEY_BESIDE = (
    ApiKey.id.label("key_id"), ApiKey.team.label("key_team"), ApiKey.admin.label("key_admin"),
    ApiKey.key_hash.label("key_hash"), ApiKey.revoked_at.label("key_revoked_at"),
)


def beside_key(statement: Select) -> Select:
    """``statement``, a read of at most one row, joined to the key of a token (parameter ``digest``): one statement
    and one round trip for both, where :func:`find` and the read were two. Its rows carry the key's columns as
    ``key_*`` beside the read's own names; a token of no key reads no row. Build it once per statement (SQLAlchemy
    computes a statement's cache key once per statement object)."""
    row = statement.subquery("row")
    return (
        select(*_KEY_BESIDE, *row.c).select_from(ApiKey).outerjoin(row, true())
        .where(ApiKey.key_hash == bindparam("digest"))
    )


def find_beside(db: Session | Connection, token: str, joined: Select, params: dict) -> tuple[Row | None, Row | None]:
    """``(the active key of this token, the row read)`` by ``joined`` (:func:`beside_key`): the key as :func:`find`
    gives it (``id``, ``team``, ``admin``) or None, and the row when the key is active and the read found one."""
    digest = hash_token(token)
    row = db.execute(joined, {**params, "digest": digest}).first()
    if row is None or not _active(digest, row.key_hash, row.key_revoked_at):
        return None, None
    key = _KeyFound(id=row.key_id, team=row.key_team, admin=row.key_admin)
    return key, (row if row.id is not None else None)


@dataclass(frozen=True)
class _KeyFound:
    id: str
    team: str
    admin: bool


def matches(token: str, secret: str) -> bool:
    """Constant-time comparison of a presented token with a configured one (``TETHERNET_ADMIN_KEY``)."""
    return hmac.compare_digest(hash_token(token), hash_token(secret))
