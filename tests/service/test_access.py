"""Access control: API keys of two teams on one service (in process, on a migrated database, no worker).
A key of team A cannot read, list, cancel or purge team B's simulations or campaigns (404 everywhere, as if
they did not exist); a revoked key is refused; keys are stored as hashes only; the server refuses to listen
beyond loopback without access control."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text

from app.api import auth as auth_module
from app.api.auth import KEY_CHECK_INTERVAL, RefuseToStart, startup_mode
from app.api.main import create_app
from app.core.config import Settings
from app.db import arrays
from app.db.models import Simulation, SimulationOutput, utcnow
from app.db.session import session_scope
from app.db.statuses import SimulationStatus
from app.services import keys
from tests.service.conftest import DATABASES, migrated_settings, postgres_database
from tests.service.stack import ROOT, Stack, free_port

CAMPAIGN = {
    "name": "access-2",
    "base": {"numerics": {"snapshot_count": 0}},
    "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 12]}},
}


@pytest.fixture(scope="module", params=DATABASES)
def settings(request, tmp_path_factory) -> Iterator[Settings]:
    data_dir = tmp_path_factory.mktemp("access")
    with ExitStack() as cleanup:
        extra = {}
        if request.param == "postgresql":  # a database of its own: its keys must not reach the other tests
            extra["database_url"] = cleanup.enter_context(postgres_database())
        yield migrated_settings(data_dir, queue=f"tethernet-access-{request.param}", **extra)


@pytest.fixture(scope="module")
def tokens(settings) -> dict[str, str]:
    with session_scope(settings.resolved_database_url) as session:
        return {
            "a": keys.create(session, "team-a").token,
            "b": keys.create(session, "team-b").token,
            "admin": keys.create(session, "ops", admin=True).token,
        }


@pytest.fixture(scope="module")
def client(settings, tokens):
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def succeeded_with_outputs(settings: Settings, simulation_id: str) -> None:
    """Mark a run succeeded with small stored outputs (no worker in these tests)."""
    with session_scope(settings.resolved_database_url) as session:
        row = session.get(Simulation, simulation_id)
        row.status, row.finished_at, row.progress, row.metrics = SimulationStatus.succeeded.value, utcnow(), 1.0, {}
        time = np.linspace(0.0, 1.0, 5)
        session.add(SimulationOutput(
            simulation_id=simulation_id, sample_count=5, snapshot_count=1,
            timeseries=arrays.encode({"time": time, "area": time**2}),
            snapshots=arrays.encode({"time": np.zeros(1), "points": np.zeros((1, 4, 3)),
                                     "polylines": np.array([[0, 1, 2, 3]])}),
        ))


@pytest.fixture(scope="module")
def work(client, settings, tokens) -> dict[str, str]:
    """One run of each team, finished with outputs, and one campaign of team B."""
    ids = {}
    for team in ("a", "b"):
        response = client.post("/v1/simulations", json={}, headers=auth(tokens[team]))
        assert response.status_code == 202, response.text
        ids[f"sim_{team}"] = response.json()["id"]
        succeeded_with_outputs(settings, ids[f"sim_{team}"])
    response = client.post("/v1/campaigns", json=CAMPAIGN, headers=auth(tokens["b"]))
    assert response.status_code == 202, response.text
    ids["campaign_b"] = response.json()["id"]
    return ids


def test_a_call_without_a_key_is_401_once_keys_exist(client, work):
    for method, path in (("GET", "/v1/simulations"), ("POST", "/v1/simulations"), ("GET", "/v1/campaigns"),
                         ("GET", f"/v1/simulations/{work['sim_a']}"), ("GET", "/v1/keys")):
        response = client.request(method, path, json={} if method == "POST" else None)
        assert response.status_code == 401, (method, path, response.text)
        assert response.headers["www-authenticate"] == "Bearer"
        assert "API key is required" in response.json()["detail"]
    # Health and materials stay public (load balancers, the dashboard's badge). Health answers by its own
    # rules: 503 here, since jobs are queued and no worker is alive, but never 401.
    health = client.get("/v1/health")
    assert health.status_code in (200, 503) and "workers" in health.json(), health.text
    assert client.get("/v1/materials").status_code == 200


PUBLIC = ("/v1/health", "/v1/materials")
"""The only /v1 paths answered without a key (load balancers, the dashboard's badge and material list)."""
BODIES = {"/v1/campaigns": CAMPAIGN, "/v1/estimates/campaign": CAMPAIGN, "/v1/keys": {"team": "x"}}
"""A valid body of each operation that takes one (``{}``, the default scenario, for the others): an unknown key
answers 401 only past the body's validation."""


def _operations(client, work):
    """Every /v1 operation of the OpenAPI document but the public ones: (method, URL, body, its answers)."""
    ids = {"simulation_id": work["sim_a"], "campaign_id": work["campaign_b"], "key_id": "0" * 12}
    for path, operations in client.get("/openapi.json").json()["paths"].items():
        if not path.startswith("/v1/") or path.startswith(PUBLIC):
            continue
        for method, operation in operations.items():
            body = BODIES.get(path, {}) if "requestBody" in operation else None
            yield method.upper(), path.format(**ids), body, operation["responses"]


def test_every_operation_but_health_and_materials_refuses_a_call_without_a_valid_key(client, work):
    """Found by an audit: both estimates answered 200 without a key and with an unknown one, and their OpenAPI
    operations listed no 401, so the fuzzer's check of a call without the key skipped them. Each operation of
    the document is asked here, so that a route added without the key's check fails this test."""
    asked = []
    for method, url, body, answers in _operations(client, work):
        asked.append(f"{method} {url}")
        assert "401" in answers, (method, url)
        for headers in ({}, auth("tn_unknown_" + "0" * 32)):
            response = client.request(method, url, json=body, headers=headers)
            assert response.status_code == 401, (method, url, headers, response.text[:300])
    assert "POST /v1/estimates/simulation" in asked and "POST /v1/estimates/campaign" in asked
    assert len(asked) >= 15, asked


SIMULATION_READS = ("", "/timeseries", "/snapshots", "/timeseries?format=csv")
CAMPAIGN_READS = ("", "/results", "/results?format=csv", "/results?format=parquet", "/sensitivity", "/capture")


def test_a_team_sees_its_own_work(client, tokens, work):
    for suffix in SIMULATION_READS:
        response = client.get(f"/v1/simulations/{work['sim_b']}{suffix}", headers=auth(tokens["b"]))
        assert response.status_code == 200, (suffix, response.text)
    for suffix in CAMPAIGN_READS:
        response = client.get(f"/v1/campaigns/{work['campaign_b']}{suffix}", headers=auth(tokens["b"]))
        assert response.status_code == 200, (suffix, response.text)
    listed = client.get("/v1/simulations", params={"include_members": "true"}, headers=auth(tokens["b"])).json()
    assert {item["id"] for item in listed["items"]} >= {work["sim_b"]} and listed["total"] == 3  # 1 + 2 members


def test_another_teams_work_does_not_exist_for_a_key(client, tokens, work):
    a = auth(tokens["a"])
    for suffix in SIMULATION_READS:
        response = client.get(f"/v1/simulations/{work['sim_b']}{suffix}", headers=a)
        assert response.status_code == 404, (suffix, response.text)
    for suffix in CAMPAIGN_READS:
        response = client.get(f"/v1/campaigns/{work['campaign_b']}{suffix}", headers=a)
        assert response.status_code == 404, (suffix, response.text)
    # Lists: only team A's rows, and no filter reaches B's (its campaign's members included).
    listed = client.get("/v1/simulations", params={"include_members": "true"}, headers=a).json()
    assert [item["id"] for item in listed["items"]] == [work["sim_a"]] and listed["total"] == 1
    by_campaign = client.get("/v1/simulations", params={"campaign_id": work["campaign_b"]}, headers=a).json()
    assert by_campaign["total"] == 0
    assert client.get("/v1/campaigns", headers=a).json()["total"] == 0
    assert client.get("/v1/campaigns", headers=auth(tokens["b"])).json()["total"] == 1
    # Cancel and purge: 404, and B's work is untouched.
    assert client.delete(f"/v1/simulations/{work['sim_b']}", headers=a).status_code == 404
    assert client.delete(f"/v1/simulations/{work['sim_b']}", params={"purge": "true"}, headers=a).status_code == 404
    assert client.delete(f"/v1/campaigns/{work['campaign_b']}", headers=a).status_code == 404
    assert client.delete(f"/v1/campaigns/{work['campaign_b']}", params={"purge": "true"},
                         headers=a).status_code == 404
    b = auth(tokens["b"])
    assert client.get(f"/v1/simulations/{work['sim_b']}", headers=b).json()["status"] == "succeeded"
    campaign = client.get(f"/v1/campaigns/{work['campaign_b']}", headers=b).json()
    assert campaign["status"] == "queued" and campaign["counts"]["queued"] == 2


def test_x_api_key_header_is_accepted(client, tokens, work):
    response = client.get(f"/v1/simulations/{work['sim_a']}", headers={"X-API-Key": tokens["a"]})
    assert response.status_code == 200


def test_keys_are_stored_as_hashes_only(settings, tokens):
    engine = create_engine(settings.resolved_database_url)
    try:
        with engine.connect() as connection:
            rows = [tuple(str(v) for v in row) for row in connection.execute(text("SELECT * FROM api_keys"))]
            hashes = {row[0] for row in connection.execute(text("SELECT key_hash FROM api_keys"))}
    finally:
        engine.dispose()
    assert len(rows) >= 3
    for token in tokens.values():
        assert len(token) >= 40
        assert not any(token in cell for row in rows for cell in row), "a key is stored in clear"
        assert hashlib.sha256(token.encode()).hexdigest() in hashes


def test_admin_keys_manage_keys_and_a_revoked_key_is_refused(client, tokens, work):
    assert client.get("/v1/keys", headers=auth(tokens["a"])).status_code == 403
    admin = auth(tokens["admin"])
    made = client.post("/v1/keys", json={"team": "team-a", "note": "laptop"}, headers=admin)
    assert made.status_code == 201, made.text
    new = made.json()
    assert new["key"].startswith(new["prefix"]) and new["team"] == "team-a" and not new["admin"]
    listed = client.get("/v1/keys", headers=admin).json()["items"]
    assert new["id"] in {k["id"] for k in listed} and all("key" not in k for k in listed)
    assert client.get(f"/v1/simulations/{work['sim_a']}", headers=auth(new["key"])).status_code == 200

    revoked = client.delete(f"/v1/keys/{new['id']}", headers=admin)
    assert revoked.status_code == 200 and revoked.json()["revoked_at"]
    response = client.get(f"/v1/simulations/{work['sim_a']}", headers=auth(new["key"]))
    assert response.status_code == 401 and "unknown or revoked" in response.json()["detail"]
    assert new["id"] not in {k["id"] for k in client.get("/v1/keys", headers=admin).json()["items"]}
    assert new["id"] in {k["id"] for k in client.get("/v1/keys?include_revoked=true", headers=admin).json()["items"]}
    # Bad input names the field.
    bad = client.post("/v1/keys", json={"team": "no spaces"}, headers=admin)
    assert bad.status_code == 422 and bad.json()["field"] == "team"
    assert client.delete("/v1/keys/nope", headers=admin).status_code == 404
    assert client.get("/v1/simulations", headers=auth("tn_not-a-key")).status_code == 401


def test_the_cli_manages_keys_on_the_database(settings):
    env = {"TETHERNET_DATA_DIR": str(settings.data_dir), "PATH": "/usr/bin:/bin"}
    if settings.database_url:
        env["TETHERNET_DATABASE_URL"] = settings.database_url

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "tethernet", "keys", *args], env=env, cwd=ROOT,
                              capture_output=True, text=True, timeout=120)

    created = cli("create", "--team", "cli-team", "--note", "from the CLI")
    assert created.returncode == 0, created.stderr
    token = created.stdout.strip()
    key_id = created.stderr.split()[1]
    with session_scope(settings.resolved_database_url) as session:
        assert keys.find(session, token).team == "cli-team"
    listed = cli("list")
    assert key_id in listed.stdout and "cli-team" in listed.stdout and token not in listed.stdout
    assert cli("revoke", key_id).returncode == 0
    with session_scope(settings.resolved_database_url) as session:
        assert keys.find(session, token) is None
    assert key_id not in cli("list").stdout and key_id in cli("list", "--all").stdout
    bad = cli("create", "--team", "bad team")
    assert bad.returncode == 2 and "team" in bad.stderr
    assert cli("revoke", "nope").returncode == 2


def test_the_cli_names_an_unmigrated_database(tmp_path):
    env = {"TETHERNET_DATA_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-m", "tethernet", "keys", "list"], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "tethernet db upgrade" in done.stderr and "Traceback" not in done.stderr


def test_modes_at_start_up(tmp_path):
    empty = Settings(data_dir=tmp_path)  # no database yet: no key
    mode, message = startup_mode(empty, "127.0.0.1")
    assert mode == "auto" and "OPEN" in message  # open while no key exists, not pinned open
    assert startup_mode(Settings(data_dir=tmp_path, auth="open"), "127.0.0.1")[0] == "open"
    with pytest.raises(RefuseToStart, match="refusing to listen on 0.0.0.0"):
        startup_mode(empty, "0.0.0.0")
    with pytest.raises(RefuseToStart):
        startup_mode(Settings(data_dir=tmp_path, auth="open"), "192.168.1.20")
    assert startup_mode(Settings(data_dir=tmp_path, allow_open=True), "0.0.0.0")[0] == "auto"
    assert startup_mode(Settings(data_dir=tmp_path, auth="open", allow_open=True), "0.0.0.0")[0] == "open"
    keyed = Settings(data_dir=tmp_path, admin_key="k" * 40)
    assert startup_mode(keyed, "0.0.0.0")[0] == "required"  # pinned: revoking every key cannot open it
    assert startup_mode(keyed, "::1")[0] == "auto"


def test_serve_refuses_to_listen_on_all_addresses_without_keys(tmp_path):
    env = {"TETHERNET_DATA_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    process = subprocess.run(
        [sys.executable, "-m", "tethernet", "serve", "--host", "0.0.0.0", "--port", str(free_port())],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert process.returncode != 0
    assert "refusing to listen on 0.0.0.0 without access control" in process.stderr
    assert "TETHERNET_ALLOW_OPEN" in process.stderr and "tethernet keys create" in process.stderr


def test_the_admin_key_of_the_environment(settings, tokens, work):
    secret = "tn_" + "x" * 40
    configured = Settings(data_dir=settings.data_dir, database_url=settings.database_url, queue=settings.queue,
                          admin_key=secret, auth="required")
    with TestClient(create_app(configured)) as client:
        assert client.get("/v1/keys", headers=auth(secret)).status_code == 200
        assert client.get("/v1/keys", headers=auth(secret + "y")).status_code == 401


def test_a_key_made_while_the_service_runs_open_turns_access_control_on(tmp_path):
    """Started on loopback with no key (``auto``: open while none exists), the service tells its log that
    ``tethernet keys create`` turns access control on; the first key made while it runs must do so within
    ``KEY_CHECK_INTERVAL``. It used to pin the running service to ``open`` at start-up: after the key was made,
    a call without one still listed every team's work (200), for good."""
    stack = Stack(tmp_path)
    try:
        stack.cli("db", "upgrade")
        stack.start_api()
        assert stack.client.get("/v1/simulations").status_code == 200  # open: no key exists yet
        token = stack.cli("keys", "create", "--team", "first-team").stdout.strip()
        made = time.monotonic()
        while stack.client.get("/v1/simulations").status_code == 200 and time.monotonic() - made < 10:
            time.sleep(0.05)
        refused = stack.client.get("/v1/simulations")
        assert refused.status_code == 401, refused.text
        # The interval plus what the machine's load adds to a call and to the polling (generous: a shared host).
        assert time.monotonic() - made < KEY_CHECK_INTERVAL + 3.0
        allowed = stack.client.get("/v1/simulations", headers={"Authorization": f"Bearer {token}"})
        assert allowed.status_code == 200, allowed.text
        assert allowed.json()["total"] == 0
    finally:
        stack.close()


def test_the_check_for_a_key_is_asked_again_after_its_interval(tmp_path, monkeypatch):
    """In process, on a database of its own: with no key the service is open; a key made in the database is
    seen once the process's last answer is older than ``KEY_CHECK_INTERVAL`` (set to 0 here: at the next
    call), and so is its revocation."""
    monkeypatch.setattr(auth_module, "KEY_CHECK_INTERVAL", 0.0)
    auth_module.forget_key_check()
    fresh = migrated_settings(tmp_path, auth="auto")
    with TestClient(create_app(fresh)) as client:
        assert client.get("/v1/simulations").status_code == 200
        with session_scope(fresh.resolved_database_url) as session:
            made = keys.create(session, "late-team")
        assert client.get("/v1/simulations").status_code == 401
        assert client.get("/v1/simulations", headers=auth(made.token)).status_code == 200
        with session_scope(fresh.resolved_database_url) as session:
            keys.revoke(session, made.row.id)
        assert client.get("/v1/simulations", headers=auth(made.token)).status_code == 401
        assert client.get("/v1/simulations").status_code == 200  # no active key: open again (loopback's auto)


def test_with_a_key_cache_a_key_revoked_elsewhere_is_trusted_for_that_long_and_refused_after(tmp_path, monkeypatch):
    """``TETHERNET_KEY_CACHE_SECONDS=5``, on a clock of the test's own: a key revoked in the database (as another
    process or ``tethernet keys revoke`` does) is still accepted within the 5 s, by the access check and by the
    one-read GET of a run, and refused after them; a key revoked through this process is refused at once."""
    now = [1000.0]
    monkeypatch.setattr(auth_module, "time", type("Clock", (), {"monotonic": staticmethod(lambda: now[0])}))
    auth_module.forget_key_check()
    cached = migrated_settings(tmp_path, auth="required", key_cache_seconds=5.0)
    with session_scope(cached.resolved_database_url) as session:
        elsewhere = keys.create(session, "cache-team")
        here = keys.create(session, "cache-team")
        admin = keys.create(session, "ops", admin=True)
    try:
        with TestClient(create_app(cached)) as client:
            for made in (elsewhere, here):
                assert client.get("/v1/simulations", headers=auth(made.token)).status_code == 200
            with session_scope(cached.resolved_database_url) as session:
                keys.revoke(session, elsewhere.row.id)
            now[0] += 4.9
            assert client.get("/v1/simulations", headers=auth(elsewhere.token)).status_code == 200
            assert client.get("/v1/simulations/absent", headers=auth(elsewhere.token)).status_code == 404
            now[0] += 0.2
            assert client.get("/v1/simulations", headers=auth(elsewhere.token)).status_code == 401
            assert client.get("/v1/simulations/absent", headers=auth(elsewhere.token)).status_code == 401

            assert client.delete(f"/v1/keys/{here.row.id}", headers=auth(admin.token)).status_code == 200
            assert client.get("/v1/simulations", headers=auth(here.token)).status_code == 401
    finally:
        auth_module.forget_key_check()


def test_without_a_key_cache_a_key_revoked_elsewhere_is_refused_at_the_next_call(tmp_path):
    """The default (``TETHERNET_KEY_CACHE_SECONDS=0``): every call looks its key up, the GET of one run too."""
    auth_module.forget_key_check()
    strict = migrated_settings(tmp_path, auth="required")
    assert strict.key_cache_seconds == 0
    with session_scope(strict.resolved_database_url) as session:
        made = keys.create(session, "strict-team")
    with TestClient(create_app(strict)) as client:
        assert client.get("/v1/simulations/absent", headers=auth(made.token)).status_code == 404
        with session_scope(strict.resolved_database_url) as session:
            keys.revoke(session, made.row.id)
        assert client.get("/v1/simulations/absent", headers=auth(made.token)).status_code == 401
        assert client.get("/v1/simulations", headers=auth(made.token)).status_code == 401


def test_a_key_cache_beyond_its_range_is_refused_naming_the_setting(tmp_path):
    with pytest.raises(ValueError, match="key_cache_seconds"):
        Settings(data_dir=tmp_path, key_cache_seconds=61)
    with pytest.raises(ValueError, match="key_cache_seconds"):
        Settings(data_dir=tmp_path, key_cache_seconds=-1)
