"""Time series served streamed and paged: the pieces join into the same JSON and CSV as the stored
arrays, and ``offset``/``limit`` return exactly that slice."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.db import arrays
from app.db.session import session_factory
from app.services import outputs
from app.services.submission import simulation_row
from sim import Scenario, simulate
from tests.service.conftest import migrated_settings
from worker import jobs

TINY = {"net": {"knots_per_side": 3}, "numerics": {"t_end": 1.0, "output_interval": 1e-4, "snapshot_count": 2,
                                                "stop_after_first_expansion": False}}


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    settings = migrated_settings(tmp_path_factory.mktemp("paging"))
    scenario = Scenario.model_validate(TINY)
    session = session_factory(settings.resolved_database_url)()
    row = simulation_row(scenario)
    session.add(row)
    session.commit()
    claim = jobs.claim(session, row.id, 30, 3)
    result = simulate(scenario)
    assert jobs.store_success(session, claim, result)
    session.close()
    with TestClient(create_app(settings)) as client:
        yield client, row.id, result.timeseries()


def test_the_whole_series_streamed_equals_the_stored_arrays(stored):
    client, simulation_id, series = stored
    assert len(series["time"]) > 2 * outputs.CHUNK  # several pieces
    body = client.get(f"/v1/simulations/{simulation_id}/timeseries").json()
    assert body["sample_count"] == body["returned"] == len(series["time"]) and body["offset"] == 0
    for name, values in series.items():
        assert body["columns"][name] == np.asarray(values).tolist(), name
    rows = list(csv.DictReader(io.StringIO(client.get(f"/v1/simulations/{simulation_id}/timeseries",
                                                      params={"format": "csv"}).text)))
    assert [float(r["area"]) for r in rows] == np.asarray(series["area"]).tolist()


def test_a_page_is_the_slice_asked_for(stored):
    client, simulation_id, series = stored
    page = client.get(f"/v1/simulations/{simulation_id}/timeseries", params={"offset": 4000, "limit": 300}).json()
    assert page["offset"] == 4000 and page["returned"] == 300 and page["sample_count"] == len(series["time"])
    assert page["columns"]["time"] == np.asarray(series["time"][4000:4300]).tolist()
    tail = client.get(f"/v1/simulations/{simulation_id}/timeseries",
                      params={"offset": len(series["time"]) - 5, "limit": 100, "format": "csv"}).text
    assert len(tail.strip().splitlines()) == 1 + 5
    past = client.get(f"/v1/simulations/{simulation_id}/timeseries", params={"offset": 10**9}).json()
    assert past["returned"] == 0 and all(v == [] for v in past["columns"].values())


def test_encoding_round_trip_is_unchanged():
    data = {"time": np.arange(3.0)}
    assert arrays.decode(arrays.encode(data))["time"].tolist() == [0.0, 1.0, 2.0]
