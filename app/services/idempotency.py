"""``Idempotency-Key`` on POST (the convention of payment APIs): the first answer to a key is stored in
the same transaction as what it created, so a client that retries after a lost answer (a connection
error, an API killed mid-request) gets that first answer again instead of a second job. The same key
with a different body is refused (422 naming the header). Keys are kept 24 hours (worker.sweeper)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core.errors import Problem
from app.db.models import IdempotencyKey, utcnow

HEADER = "Idempotency-Key"
HELP = (
    "Any unique string (e.g. a UUID): a retry with the same key and body returns the first answer instead "
    "of submitting again; the same key with another body answers 422. Kept 24 hours."
)


@dataclass(frozen=True)
class Replay:
    """The stored first answer to a key."""

    status_code: int
    response: dict[str, Any]


def digest(body: BaseModel) -> str:
    """SHA-256 of the validated request (so that key order and whitespace do not matter)."""
    return hashlib.sha256(json.dumps(body.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()


def scope_of(resource: str, team: str | None) -> str:
    """The namespace of keys: one per route and team, so that a key can never replay another team's answer
    (the team is hashed to fit the column)."""
    if team is None:
        return resource
    return f"{resource}:{hashlib.sha256(team.encode()).hexdigest()[:16]}"


def check_key(key: str) -> str:
    if not key or len(key) > 255 or not key.isprintable():
        message = "must be 1 to 255 printable characters"
        raise Problem(422, "Invalid input", f"{HEADER}: {message}", kind="invalid-input", field=HEADER,
                      errors=[{"field": HEADER, "message": message, "type": "idempotency_key"}])
    return key


def replay(session: Session, scope: str, key: str, request_hash: str) -> Replay | None:
    """The first answer to ``key`` if there is one; a 422 if it was first used with another body."""
    row = session.get(IdempotencyKey, (scope, key))
    if row is None:
        return None
    if row.request_hash != request_hash:
        message = (f"{key!r} was first used with a different request body; use a new key for a new request "
                   "(a retry must repeat the body exactly)")
        raise Problem(422, "Idempotency key reused", f"{HEADER}: {message}", kind="idempotency-key-reused",
                      field=HEADER, errors=[{"field": HEADER, "message": message, "type": "idempotency_key"}])
    return Replay(row.status_code, dict(row.response))


def remember(session: Session, scope: str, key: str, request_hash: str, status_code: int,
             response: dict[str, Any]) -> None:
    """Add the answer to the session (committed with the resource it describes)."""
    session.add(IdempotencyKey(scope=scope, key=key, request_hash=request_hash, status_code=status_code,
                               response=response, created_at=utcnow()))


def commit_or_replay(session: Session, scope: str, key: str | None, request_hash: str | None) -> Replay | None:
    """Commit what the request created with its key; None once committed. If a concurrent request committed
    the same key a moment ago (the key's unique row), roll back and return that request's first answer; any
    other integrity error is raised."""
    try:
        session.commit()
        return None
    except IntegrityError:
        session.rollback()
        prior = replay(session, scope, key, request_hash) if key is not None else None
        if prior is None:
            raise
        return prior


def forget(session: Session, scope: str, key: str) -> None:
    """Drop a key whose request ended in an error, so that a retry is processed anew."""
    row = session.get(IdempotencyKey, (scope, key))
    if row is not None:
        session.delete(row)
        session.commit()
