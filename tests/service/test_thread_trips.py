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
