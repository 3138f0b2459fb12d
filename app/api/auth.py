"""Who is calling: the API key of a request (``Authorization: Bearer <key>`` or ``X-API-Key: <key>``)
and the team whose work it may see.

Modes (``TETHERNET_AUTH``): ``required``, every ``/v1`` call but health and materials needs a valid key;
``open``, no access control (a call without a key sees every team's work); ``auto`` (default), open
while no active key exists (neither in the database nor ``TETHERNET_ADMIN_KEY``), required as soon as
one does. A key that is presented is always checked, in every mode: an unknown or revoked one is 401.

A key is looked up in the database on every call unless ``TETHERNET_KEY_CACHE_SECONDS`` lets a process trust a
key it found for that long (:data:`_known_keys`): a key revoked elsewhere (another API process, ``tethernet keys
revoke``) is then still accepted by this process for up to that long.
"""

from __future__ import annotations

import ipaddress
import time
from dataclasses import dataclass
from functools import cache, partial
from typing import Annotated

from fastapi import Depends
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import Connection, Row, Select
from sqlalchemy.orm import Session

from app.api.deps import SettingsDep
from app.api.reads import read_in_thread, read_once
from app.core.config import Settings
from app.core.errors import Problem
from app.services import keys

_bearer = HTTPBearer(auto_error=False, description="An API key: `Authorization: Bearer tn_...`")
_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="An API key, the same as the bearer token")


@dataclass(frozen=True)
class Access:
    """The caller: ``team`` None means an open service (every team's work is visible)."""

    team: str | None
    admin: bool = False
    key_id: str | None = None

    def sees(self, team: str | None) -> bool:
        return self.team is None or self.team == team

    def scoped(self, statement: Select, column) -> Select:
        """``statement`` restricted to the caller's team."""
        return statement if self.team is None else statement.where(column == self.team)


OPEN = Access(team=None)

AUTH_RESPONSES = {401: {"description": "No valid API key (problem+json)", "content": {"application/problem+json": {}}}}
"""The answers every route behind a key may give, for the OpenAPI document (``APIRouter(responses=...)``)."""
ADMIN_RESPONSES = {
    **AUTH_RESPONSES,
    403: {"description": "The key is not an admin key (problem+json)", "content": {"application/problem+json": {}}},
}


def _unauthorized(detail: str) -> Problem:
    return Problem(401, "Unauthorized", detail, kind="unauthorized", headers={"WWW-Authenticate": "Bearer"})


def _presented(bearer: HTTPAuthorizationCredentials | None, header: str | None) -> str | None:
    token = (bearer.credentials if bearer is not None else None) or header
    return token.strip() if token else None


async def authenticate(
    settings: SettingsDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)] = None,
    header: Annotated[str | None, Depends(_header)] = None,
) -> Access:
    """The caller's access, the key looked up before the route runs (the admin routes, :func:`require_admin`).
    On the event loop: a plain function would cost every request a trip through the thread pool (measured in
    bench/api_load.py). The look-ups of a key, or of whether one exists, are reads of one statement each on a
    connection of their own (:func:`app.api.reads.read_once`: on the loop for a SQLite file, in a thread for a
    server)."""
    return await (await _caller(settings, _presented(bearer, header))).access()


async def identify(
    settings: SettingsDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)] = None,
    header: Annotated[str | None, Depends(_header)] = None,
) -> Caller:
    """:func:`authenticate` for the routes of the work itself: the key presented is looked up with the route's
    own read (:meth:`Caller.read_row`, the GET of one run) or on its session in its thread (:meth:`Caller.access_in`,
    the others), in the route's one trip through the thread pool instead of a trip of its own before it. What
    needs no database (no key, the environment's admin key, an open service) is decided here, before the
    route's parameters are used. A body or query that is not valid answers 422 before an unknown key's 401."""
    return await _caller(settings, _presented(bearer, header))


async def _caller(settings: Settings, token: str | None) -> Caller:
    """The caller as far as it is known without looking a key up: what every mode decides without the database
    (the environment's admin key, an open service, a call without a key), else the key to look up."""
    url = settings.resolved_database_url
    if token:
        secret = settings.admin_key.get_secret_value() if settings.admin_key is not None else None
        if secret is not None and keys.matches(token, secret):
            return Caller(url, Access(team=keys.ENV_ADMIN_TEAM, admin=True, key_id=keys.ENV_ADMIN_ID))
        trusted_for = settings.key_cache_seconds
        return Caller(url, _remembered(url, token, trusted_for), token, trusted_for)
    if settings.auth == "open":
        return Caller(url, OPEN)
    if settings.auth == "auto" and settings.admin_key is None and not await _any_active_key(settings):
        return Caller(url, OPEN)
    raise _unauthorized("an API key is required: send `Authorization: Bearer <key>` or `X-API-Key: <key>`")


@dataclass(frozen=True)
class Caller:
    """Who calls: ``known``, or the ``token`` of a key still to be looked up in the database at ``url`` (and
    remembered for ``trusted_for`` seconds once found, ``TETHERNET_KEY_CACHE_SECONDS``).

    By default a key is looked up on every call (a revoked key is refused from the next call on, in every
    process). The GET of one run reads the key and the run in one statement (:meth:`read_row`): on a database
    server, one trip through the thread pool, one pooled connection and one round trip."""

    url: str
    known: Access | None = None
    token: str | None = None
    trusted_for: float = 0.0

    async def access(self) -> Access:
        if self.known is not None:
            return self.known
        asked = time.monotonic()
        return self._admitted(await read_once(self.url, partial(keys.find, token=self.token)), asked)

    async def read_row(self, statement: Select, params: dict) -> tuple[Access, Row | None]:
        """``(the caller's access, the row statement reads with params, or None)``; an unknown or revoked key is
        refused (401). ``statement`` reads at most one row and selects its table's primary key as ``id``. With a
        key to look up, the key and the row are one statement (:func:`app.services.keys.beside_key`): one round trip
        on one pooled connection, and on a database server one trip through the thread pool."""
        if self.known is not None:
            return self.known, await read_once(self.url, partial(_first_row, statement=statement, params=params))
        asked = time.monotonic()
        key, row = await read_once(
            self.url, partial(keys.find_beside, token=self.token, joined=_beside_key(statement), params=params)
        )
        return self._admitted(key, asked), row

    def access_in(self, db: Session | Connection) -> Access:
        """:meth:`access` for a route that runs in a thread: the key looked up on the route's own session or
        connection (on a database server a trip through the thread pool and a pooled connection fewer)."""
        if self.known is not None:
            return self.known
        asked = time.monotonic()
        return self._admitted(keys.find(db, self.token), asked)

    def _admitted(self, key: Row | None, asked: float) -> Access:
        if key is None:
            raise _unauthorized("the API key is unknown or revoked")
        access = Access(team=key.team, admin=key.admin, key_id=key.id)
        if self.trusted_for > 0:
            _remember(self.url, self.token, access, asked)
        return access


def _first_row(connection: Connection, statement: Select, params: dict) -> Row | None:
    return connection.execute(statement, params).first()


@cache  # a statement is hashed by identity: each one read is joined to a key once, as SQLAlchemy's cache wants
def _beside_key(statement: Select) -> Select:
    return keys.beside_key(statement)


_known_keys: dict[tuple[str, str], tuple[float, Access]] = {}
"""Keys this process found, by database URL and the key's hash: when each was asked (``time.monotonic()``) and
its access. Only keys found are kept (an unknown token is asked every time, so a key just made works at once),
so the entries are at most the database's keys; :data:`KNOWN_KEYS_LIMIT` bounds them anyway."""
KNOWN_KEYS_LIMIT = 10_000


def _remembered(url: str, token: str, trusted_for: float) -> Access | None:
    if trusted_for <= 0:
        return None
    entry = _known_keys.get((url, keys.hash_token(token)))
    if entry is None or time.monotonic() - entry[0] > trusted_for:
        return None
    return entry[1]


def _remember(url: str, token: str, access: Access, asked: float) -> None:
    if len(_known_keys) >= KNOWN_KEYS_LIMIT:
        _known_keys.clear()
    _known_keys[(url, keys.hash_token(token))] = (asked, access)  # trusted from when it was asked, not answered


KEY_CHECK_INTERVAL = 1.0
"""How long an API process goes on with its last answer to "does an active key exist?" in ``auto`` mode [s]:
the first key made turns access control on within this time (a call that presents a key is checked every
time). Asked on every call, the look-up was a trip through the thread pool and a round trip per call that
presented no key: on PostgreSQL + Redis with ``--workers 2`` a GET of one run took 2.5-2.8 instead of 1.6 ms
of the API's CPU (wrk, 6 connections; bench/api_load.py, fifteenth session)."""
_key_checks: dict[str, tuple[float, bool]] = {}


async def _any_active_key(settings: Settings) -> bool:
    url = settings.resolved_database_url
    checked = _key_checks.get(url)
    asked = time.monotonic()
    if checked is not None and asked - checked[0] <= KEY_CHECK_INTERVAL:
        return checked[1]
    exists = await read_once(url, keys.active_exists)
    _key_checks[url] = (asked, exists)  # the time it was asked, not answered: never trusted longer than the interval
    return exists


def forget_key_check() -> None:
    """Ask the database again at the next call whether a key exists, and about every key (a key was made or
    revoked in this process)."""
    _key_checks.clear()
    _known_keys.clear()


AccessDep = Annotated[Access, Depends(authenticate)]
CallerDep = Annotated[Caller, Depends(identify)]


def require_admin(access: AccessDep) -> Access:
    if not access.admin:
        raise Problem(403, "Forbidden", "managing API keys needs an admin key (tethernet keys create --admin)",
                      kind="forbidden")
    return access


AdminDep = Annotated[Access, Depends(require_admin)]


# ------------------------------------------------------------------------------------------- start-up check


def is_loopback(host: str) -> bool:
    if host in ("localhost", "ip6-localhost"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def keys_exist(settings: Settings) -> bool:
    """Whether an active key exists (the environment's or one in the database; an unmigrated or
    unreachable database counts as none)."""
    if settings.admin_key is not None:
        return True
    try:
        return read_in_thread(settings.resolved_database_url, keys.active_exists)
    except Exception:  # noqa: BLE001 - no table yet, or no database: no key
        return False


class RefuseToStart(RuntimeError):
    pass


def startup_mode(settings: Settings, host: str) -> tuple[str, str]:
    """``(mode, message)`` for a server about to listen on ``host``: the mode it must run in and a line
    for the log. Raises RefuseToStart when it would listen beyond loopback with no access control."""
    loopback = is_loopback(host)
    have_keys = keys_exist(settings) if settings.auth != "open" else False
    allowed = "set TETHERNET_ALLOW_OPEN=true to allow it"
    if settings.auth == "required":
        if not have_keys:
            return "required", (
                "access control: API keys required, but none exists yet: every call will be refused (401) until "
                "`tethernet keys create --team T` or TETHERNET_ADMIN_KEY provides one"
            )
        return "required", "access control: API keys required"
    if settings.auth == "open" or not have_keys:
        why = "TETHERNET_AUTH=open" if settings.auth == "open" else "no API key exists"
        if not loopback and not settings.allow_open:
            raise RefuseToStart(
                f"refusing to listen on {host} without access control ({why}): anyone who can reach the port could "
                f"read and cancel every team's work. Create a key (`tethernet keys create --team T --admin`), set "
                f"TETHERNET_ADMIN_KEY, or {allowed}."
            )
        if settings.auth == "open":
            return "open", f"access control: OPEN ({why}): any caller sees and cancels every run"
        # Still auto: each call checks whether a key exists, so the first key made turns access control on
        # in this running service (pinning it open here left it open after `tethernet keys create`).
        return "auto", (
            f"access control: OPEN ({why}): any caller sees and cancels every run; "
            "`tethernet keys create --team T` turns access control on"
        )
    # auto with keys: beyond loopback, pin the mode so that revoking the last key does not open the port.
    return ("auto" if loopback else "required"), "access control: API keys required"
