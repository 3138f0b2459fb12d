"""The API's hot paths on the event loop: each trip through the thread pool costs a request a thread's wake-up and
two hand-overs of the interpreter lock (bench/api_load.py: about a sixth of a GET's CPU under a paced load).
FastAPI runs every plain-function dependency and plain-function route there; what needs no I/O must not go."""

from __future__ import annotations

import json
from pathlib import Path

import anyio.to_thread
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


@pytest.fixture
def trips(monkeypatch):
    """The names of the callables sent to the thread pool (anyio's, which Starlette's and FastAPI's use)."""
    sent: list[str] = []
    run_sync = anyio.to_thread.run_sync

    async def counting(func, *args, **kwargs):
        inner = getattr(func, "keywords", {}).get("function", getattr(func, "func", func))
        sent.append(getattr(inner, "__name__", repr(inner)))
        return await run_sync(func, *args, **kwargs)

    monkeypatch.setattr(anyio.to_thread, "run_sync", counting)
    return sent


def test_the_get_of_one_run_takes_one_trip_through_the_thread_pool_its_routes(client, trips):
    """An open service, no key: the route's own read only. The settings' dependency (an attribute read) took a
    trip of its own on every call of every route before."""
    submitted = client.post("/v1/simulations", json=json.loads(BASELINE.read_text()))
    assert submitted.status_code == 202, submitted.text
    trips.clear()
    answer = client.get(submitted.headers["Location"])
    assert answer.status_code == 200 and answer.json()["status"] == "queued"
    assert trips == ["get_one"]


def test_the_lists_the_dashboard_polls_are_serialized_in_their_routes_thread(client, trips):
    """The list of runs and a campaign's status: the route, then the session's close (its transaction's rollback).
    A returned model took one trip more, FastAPI's validation of it against the route's ``response_model``."""
    client.post("/v1/simulations", json=json.loads(BASELINE.read_text()))
    trips.clear()
    page = client.get("/v1/simulations")
    assert page.status_code == 200 and page.json()["total"] >= 1
    assert trips == ["list_all", "close"]
    trips.clear()
    assert client.get("/v1/campaigns").status_code == 200
    assert trips == ["list_campaigns", "close"]
