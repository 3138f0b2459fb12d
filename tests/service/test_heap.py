"""The served API process settles its heap at start-up (app.api.heap); an app made for a test does not."""

from __future__ import annotations

import gc

import pytest
from fastapi.testclient import TestClient

from app.api import heap
from app.api.main import create_app
from tests.service.conftest import migrated_settings


@pytest.fixture
def collector():
    """The collector's state put back afterwards (a frozen heap would outlive the test)."""
    threshold = gc.get_threshold()
    yield
    gc.unfreeze()
    gc.set_threshold(*threshold)


def test_the_served_app_freezes_its_start_up_heap_and_spaces_young_collections(tmp_path, collector):
    gc.unfreeze()
    with TestClient(create_app(migrated_settings(tmp_path, queue="tethernet-heap"), served=True),
                    base_url="http://127.0.0.1") as client:
        assert gc.get_freeze_count() > 10_000
        assert gc.get_threshold()[0] == heap.YOUNG_COLLECTION_THRESHOLD
        assert client.get("/v1/materials").status_code == 200


def test_an_app_that_is_not_served_leaves_the_collector_alone(tmp_path, collector):
    gc.unfreeze()
    before = gc.get_threshold()
    with TestClient(create_app(migrated_settings(tmp_path, queue="tethernet-heap")), base_url="http://127.0.0.1"):
        assert gc.get_freeze_count() == 0
        assert gc.get_threshold() == before


def test_tethernet_serve_runs_the_served_app(monkeypatch):
    import uvicorn

    from app import serve

    ran = {}
    monkeypatch.setattr(uvicorn, "run", lambda target, **options: ran.update(target=target, **options))
    monkeypatch.setattr(serve, "_check_access", lambda host: True)
    assert serve._serve(type("Args", (), {"host": "127.0.0.1", "port": 8000, "workers": 2, "log_level": "info"})()) == 0
    assert ran["target"] == "app.api.main:create_served_app" and ran["factory"] is True
    module, name = ran["target"].split(":")
    assert getattr(__import__(module, fromlist=[name]), name)().state.served is True
