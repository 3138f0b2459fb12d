"""``/v1/keys``: API keys, for admin keys only (``tethernet keys`` does the same on the database)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.auth import ADMIN_RESPONSES, AdminDep, forget_key_check
from app.api.deps import SessionDep
from app.api.schemas import KeyCreated, KeyInfo, KeyPage, KeyRequest, key_info
from app.core.errors import Problem
from app.services import keys

router = APIRouter(prefix="/keys", tags=["keys"], responses=ADMIN_RESPONSES)


@router.post("", status_code=201, response_model=KeyCreated, operation_id="keys-create", summary="Create an API key")
def create_key(body: KeyRequest, session: SessionDep, _admin: AdminDep):
    """The answer holds the key itself, once: only its SHA-256 is stored."""
    made = keys.create(session, body.team, admin=body.admin, note=body.note)
    forget_key_check()
    return KeyCreated(**key_info(made.row).model_dump(), key=made.token)


@router.get("", response_model=KeyPage, operation_id="keys-list", summary="List API keys")
def list_keys(session: SessionDep, _admin: AdminDep, include_revoked: bool = False):
    return KeyPage(items=[key_info(row) for row in keys.listing(session, include_revoked=include_revoked)])


@router.delete("/{key_id}", response_model=KeyInfo, operation_id="keys-revoke", summary="Revoke an API key")
def revoke_key(key_id: str, session: SessionDep, _admin: AdminDep):
    """The key is refused (401) from now on (with ``TETHERNET_KEY_CACHE_SECONDS`` above 0, by the other API
    processes within that time); it stays listed with ``include_revoked=true``."""
    row = keys.revoke(session, key_id)
    forget_key_check()
    if row is None:
        raise Problem(404, "Not found", f"no API key {key_id}", kind="not-found", field="key_id")
    return key_info(row)
