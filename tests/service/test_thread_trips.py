"""The API's hot paths on the event loop: each trip through the thread pool costs a request a thread's wake-up and
two hand-overs of the interpreter lock (bench/api_load.py: about a sixth of a GET's CPU under a paced load).
FastAPI runs every plain-function dependency and plain-function route there; what needs no I/O must not go."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from tests.service.conftest import migrated_settings

BASELINE = Path(__file__).resolve().parents[2] / "examples" / "paper-baseline.json"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = migrated_settings(tmp_path_factory.mktemp("trips"), queue="tethernet-trips")
    with TestClient(create_app(settings), base_url="http://127.0.0.1") as test_client:
        yield test_client


def test_the_get_of_one_run_takes_no_trip_through_the_thread_pool_on_the_embedded_default(client, trips):
    """An open service, no key, a SQLite file: the route's read is made on the event loop (app.api.reads). The
    settings' dependency (an attribute read) took a trip of its own on every call of every route until the
    seventeenth session, the route's read one until the twenty-second (0.47-0.63 against 1.14-1.37 ms of the
    API's CPU per GET)."""
    submitted = client.post("/v1/simulations", json=json.loads(BASELINE.read_text()))
    assert submitted.status_code == 202, submitted.text
    trips.clear()
    answer = client.get(submitted.headers["Location"])
    assert answer.status_code == 200 and answer.json()["status"] == "queued"
    assert trips == []


def test_a_key_is_looked_up_on_the_event_loop_on_the_embedded_default(tmp_path, trips, statements):
    """With a key on every call (``TETHERNET_AUTH=required``), the GET of one run: the key's look-up and the
    route's read, both on the loop and in one statement (they were two); an unknown key is still refused."""
    from app.db.session import session_scope
    from app.services import keys

    settings = migrated_settings(tmp_path, queue="tethernet-trips-keys", auth="required")
    with session_scope(settings.resolved_database_url) as session:
        token = keys.create(session, team="trips").token
    with TestClient(create_app(settings), base_url="http://127.0.0.1") as keyed:
        headers = {"Authorization": f"Bearer {token}"}
        submitted = keyed.post("/v1/simulations", json=json.loads(BASELINE.read_text()), headers=headers)
        assert submitted.status_code == 202, submitted.text
        trips.clear()
        statements.clear()
        answer = keyed.get(submitted.headers["Location"], headers=headers)
        assert answer.status_code == 200 and answer.json()["status"] == "queued"
        assert trips == []
        assert len(statements) == 1, statements
        refused = keyed.get(submitted.headers["Location"], headers={"Authorization": "Bearer tn_unknown"})
        assert refused.status_code == 401


def test_the_reads_the_dashboard_polls_take_one_trip_through_the_thread_pool(client, trips):
    """The list of runs, the list of campaigns and a campaign's status, its sensitivity table and its capture
    summary: the route alone. A returned model took one trip more (FastAPI's validation of it against the
    route's ``response_model``), and the session's close after the route another (its transaction's
    rollback), until the routes closed it themselves (``app.api.deps.answered``)."""
    _each_dashboard_read_takes_one_trip(client, trips, {})


@pytest.mark.integration
def test_the_reads_the_dashboard_polls_with_a_key_take_one_trip_on_postgresql(tmp_path, fresh_postgres_url, trips):
    """The same reads with a key on every call on a database server: the key is looked up in the route's own
    trip, on its session (it took a trip and a pooled connection of its own first); another team's key still
    sees none of it, an unknown one is refused."""
    from app.db.session import session_scope
    from app.services import keys

    settings = migrated_settings(tmp_path, queue="tethernet-trips-pg-reads", auth="required",
                                 database_url=fresh_postgres_url)
    with session_scope(settings.resolved_database_url) as session:
        token = keys.create(session, team="trips").token
        other = keys.create(session, team="elsewhere").token
    with TestClient(create_app(settings), base_url="http://127.0.0.1") as keyed:
        location = _each_dashboard_read_takes_one_trip(keyed, trips, {"Authorization": f"Bearer {token}"})
        elsewhere = {"Authorization": f"Bearer {other}"}
        assert keyed.get("/v1/simulations", headers=elsewhere).json()["total"] == 0
        assert keyed.get(location, headers=elsewhere).status_code == 404
        assert keyed.delete(location, headers=elsewhere).status_code == 404
        assert keyed.get("/v1/campaigns", headers={"Authorization": "Bearer tn_unknown"}).status_code == 401


def _each_dashboard_read_takes_one_trip(client, trips, headers: dict[str, str]) -> str:
    """The campaign's location, once it was cancelled."""
    client.post("/v1/simulations", json=json.loads(BASELINE.read_text()), headers=headers)
    trips.clear()
    page = client.get("/v1/simulations", headers=headers)
    assert page.status_code == 200 and page.json()["total"] >= 1
    assert trips == ["list_all"]
    spec = {"name": "trips", "base": {}, "design": {"kind": "grid", "parameters": {"bullets.speed": [15.0, 20.0]}}}
    submitted = client.post("/v1/campaigns", json=spec, headers=headers)
    assert submitted.status_code == 202, submitted.text
    location = submitted.headers["Location"]
    for path, route in (("/v1/campaigns", "list_campaigns"), (location, "get_campaign"),
                        (f"{location}/sensitivity", "sensitivity"), (f"{location}/capture", "capture")):
        trips.clear()
        answer = client.get(path, headers=headers)
        assert answer.status_code == 200, (path, answer.text)
        assert trips == [route], path
    trips.clear()
    cancelled = client.delete(location, headers=headers)
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled", cancelled.text
    assert trips == ["cancel_campaign"]
    return location


@pytest.mark.integration
def test_a_key_and_the_run_it_reads_take_one_trip_on_postgresql(tmp_path, fresh_postgres_url, trips, statements):
    """With a key on every call on a database server, the GET of one run: the key's look-up and the route's read
    in one trip through the thread pool, on one pooled connection (they took two: a thread's wake-up and two
    hand-overs of the interpreter lock each), in one statement and round trip (they took two). The key is still
    checked on every call: unknown, revoked, or another team's run, as before."""
    from app.db.session import session_scope
    from app.services import keys

    settings = migrated_settings(tmp_path, queue="tethernet-trips-pg", auth="required",
                                 database_url=fresh_postgres_url)
    with session_scope(settings.resolved_database_url) as session:
        made = keys.create(session, team="trips")
        other = keys.create(session, team="elsewhere").token
    with TestClient(create_app(settings), base_url="http://127.0.0.1") as keyed:
        headers = {"Authorization": f"Bearer {made.token}"}
        submitted = keyed.post("/v1/simulations", json=json.loads(BASELINE.read_text()), headers=headers)
        assert submitted.status_code == 202, submitted.text
        location = submitted.headers["Location"]
        trips.clear()
        statements.clear()
        answer = keyed.get(location, headers=headers)
        assert answer.status_code == 200 and answer.json()["status"] == "queued"
        assert trips == ["read_in_thread"], trips
        assert len(statements) == 1, statements
        assert keyed.get(location, headers={"Authorization": f"Bearer {other}"}).status_code == 404
        assert keyed.get(f"/v1/simulations/{'0' * 32}", headers=headers).status_code == 404
        assert keyed.get(location, headers={"Authorization": "Bearer tn_unknown"}).status_code == 401
        assert keyed.get(f"/v1/simulations/{'0' * 32}", headers={"Authorization": "Bearer tn_unknown"}).status_code \
            == 401
        with session_scope(settings.resolved_database_url) as session:
            keys.revoke(session, made.row.id)
        assert keyed.get(location, headers=headers).status_code == 401


@pytest.mark.integration
def test_a_submission_with_a_key_takes_one_trip_on_postgresql(tmp_path, fresh_postgres_url, trips):
    """With a key on every call on a database server, the POST of a scenario: the key's look-up in the route's own
    trip, on the request's connection (it took a trip and a pooled connection of its own: about 0.9 ms of the
    API's CPU per POST, bench/api_load.py). An unknown or revoked key is refused before anything is stored; a body
    that is not a scenario is refused (422, as FastAPI validates it before the route) without a row either."""
    from sqlalchemy import select

    from app.db.models import Simulation
    from app.db.session import session_scope
    from app.services import keys

    settings = migrated_settings(tmp_path, queue="tethernet-trips-pg-post", auth="required",
                                 database_url=fresh_postgres_url)
    with session_scope(settings.resolved_database_url) as session:
        made = keys.create(session, team="trips")
    body = json.loads(BASELINE.read_text())

    def stored() -> list[str | None]:
        with session_scope(settings.resolved_database_url) as session:
            return list(session.scalars(select(Simulation.team)))

    with TestClient(create_app(settings), base_url="http://127.0.0.1") as keyed:
        headers = {"Authorization": f"Bearer {made.token}"}
        trips.clear()
        submitted = keyed.post("/v1/simulations", json=body, headers=headers)
        assert submitted.status_code == 202, submitted.text
        assert trips == ["submit_simulation"], trips
        assert stored() == ["trips"]
        again = keyed.post("/v1/simulations", json=body, headers={**headers, "Idempotency-Key": "trips-1"})
        assert again.status_code == 202, again.text
        assert keyed.post("/v1/simulations", json=body, headers={**headers, "Idempotency-Key": "trips-1"}).headers[
            "Idempotent-Replayed"] == "true"
        assert keyed.post("/v1/simulations", json=body, headers={"Authorization": "Bearer tn_unknown"}).status_code \
            == 401
        with session_scope(settings.resolved_database_url) as session:
            keys.revoke(session, made.row.id)
        refused = keyed.post("/v1/simulations", json=body, headers=headers)
        assert refused.status_code == 401 and refused.headers["WWW-Authenticate"] == "Bearer"
        assert keyed.post("/v1/simulations", json={"bullets": {"speed": -1}}, headers=headers).status_code == 422
        assert keyed.post("/v1/simulations", json=body).status_code == 401
    assert stored() == ["trips", "trips"]
