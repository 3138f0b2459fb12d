"""The API's edge, in process (FastAPI's TestClient) on a real migrated SQLite database and the real
SQLAlchemy broker transport, with no worker: invalid input and work beyond the limits answer 422
problem+json naming the field, and nothing is stored or queued."""

from __future__ import annotations

import sqlite3

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.core.config import Settings
from tests.service.conftest import migrated_settings

PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def settings(tmp_path_factory) -> Settings:
    data_dir = tmp_path_factory.mktemp("api")
    return migrated_settings(data_dir, queue="tethernet-validation", max_knots_per_side=21, max_t_end=10.0)


@pytest.fixture(scope="module")
def client(settings):
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def queued_messages(settings: Settings) -> int:
    path = settings.data_dir / "broker.sqlite"
    if not path.exists():
        return 0
    with sqlite3.connect(path) as connection:
        tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "kombu_message" not in tables:
            return 0
        return connection.execute("SELECT count(*) FROM kombu_message").fetchone()[0]


def stored(client) -> int:
    return client.get("/v1/simulations").json()["total"]


def assert_problem(response, status: int, field: str | None) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM
    body = response.json()
    assert body["status"] == status and body["title"] and body["detail"] and body["type"]
    if field is not None:
        assert body["field"] == field
        assert field in body["detail"]
    return body


@pytest.mark.parametrize(
    ("scenario", "field", "words"),
    [
        ({"bullets": {"speed": -1}}, "bullets.speed", "greater than 0; allowed: (0, 200] m/s"),
        ({"bullets": {"shooting_angle": 95}}, "bullets.shooting_angle", "less than 90; allowed: (0, 90) deg"),
        ({"orbit": {"raan": 360}}, "orbit.raan", "allowed: [0, 360) deg"),
        ({"net": {"material": "steel"}}, "net.material", "allowed: spectra, kevlar"),
        ({"net": {"knots_per_side": "many"}}, "net.knots_per_side", "integer"),
        ({"engine": "finite_volume"}, "engine", "mass_spring"),
        ({"numerics": {"tend": 3}}, "numerics.tend", "Extra inputs"),
        ({"net": {"knots_per_side": 22, "mesh_length": 10.0}}, "net", "200 m"),
        ({"approach": {"target_distance": 5.0}, "target": {"shape": "cylinder", "radius": 0.5}}, "target.length",
         "required for a cylinder"),
    ],
)
def test_invalid_input_is_422_naming_the_field(client, settings, scenario, field, words):
    before, messages = stored(client), queued_messages(settings)
    body = assert_problem(client.post("/v1/simulations", json=scenario), 422, field)
    assert words in body["detail"]
    assert body["errors"][0]["field"] == field
    assert stored(client) == before and queued_messages(settings) == messages


@pytest.mark.parametrize(
    ("scenario", "field", "words"),
    [
        ({"net": {"knots_per_side": 25}}, "net.knots_per_side", "allowed: 2 to 21"),
        ({"numerics": {"t_end": 12.0}}, "numerics.t_end", "allowed: (0, 10] s"),
        (
            {"net": {"knots_per_side": 5, "segments_per_cable": 5}, "numerics": {"t_end": 1.0, "time_step": 2e-5}},
            "net.segments_per_cable",
            "allowed: 1 to 4",
        ),
        (
            {"net": {"knots_per_side": 21, "segments_per_cable": 4}, "numerics": {"t_end": 10.0, "time_step": 1e-5}},
            "net.knots_per_side",
            "core-seconds",
        ),
    ],
)
def test_work_beyond_the_limits_is_422_before_queueing(client, settings, scenario, field, words):
    before, messages = stored(client), queued_messages(settings)
    body = assert_problem(client.post("/v1/simulations", json=scenario), 422, field)
    assert words in body["detail"]
    assert stored(client) == before and queued_messages(settings) == messages


def test_a_boolean_for_a_number_is_refused_at_the_field(client):
    """Over HTTP as in the library (tests/test_sim_scenario.py): ``"speed": true`` is 422 at bullets.speed,
    nothing stored; it was accepted (202) and run at 1 m/s."""
    before = stored(client)
    body = client.post("/v1/simulations", json={"bullets": {"speed": True}}).json()
    assert body["status"] == 422 and body["field"] == "bullets.speed", body
    assert body["detail"] == "bullets.speed: must be a number, not true", body
    assert stored(client) == before


def test_principal_moments_no_body_has_are_refused_at_the_inertia(client):
    """Over HTTP as in the library (tests/test_capture_cli.py): 422 at target.inertia, nothing stored."""
    scenario = {"target": {"shape": "sphere", "radius": 0.5, "inertia": [1, 1, 100]},
                "approach": {"target_distance": 6}}
    before = stored(client)
    body = client.post("/v1/simulations", json=scenario).json()
    assert body["status"] == 422 and body["field"] == "target.inertia", body
    assert body["detail"].startswith("target.inertia: J3 = 100 kg m^2 is above J1 + J2 = 2"), body
    assert stored(client) == before


def test_a_target_too_light_for_its_contact_step_is_refused_at_its_mass(client):
    """Over HTTP as in the library (tests/test_capture_work.py): 422 at target.mass, the work-limit problem,
    nothing stored; it was accepted (202) and its run failed at 1 ms as a numerical blow-up."""
    scenario = {"target": {"shape": "sphere", "radius": 0.5, "mass": 1e-30}, "approach": {"target_distance": 6}}
    before = stored(client)
    body = client.post("/v1/simulations", json=scenario).json()
    assert body["status"] == 422 and body["field"] == "target.mass", body
    assert body["type"].endswith("/work-limit") and "times finer than at its default 1000 kg" in body["detail"], body
    assert stored(client) == before


@pytest.mark.parametrize("stiffness", [3e11, 1e12])
def test_work_beyond_either_limit_names_this_services_limit(client, settings, stiffness):
    """A run beyond this service's work limit but within the library's is refused by the service's check; one
    beyond both by the library's, while validating, which named the library's 600 core-seconds."""
    scenario = {"contact": {"stiffness": stiffness}, "target": {"shape": "sphere", "radius": 0.5},
                "approach": {"target_distance": 6}}
    estimate = client.post("/v1/estimates/simulation", json=scenario)
    before = stored(client)
    body = client.post("/v1/simulations", json=scenario).json()
    assert body["status"] == 422, body
    assert f"above this service's limit of {settings.max_run_core_seconds:g}" in body["detail"], body["detail"]
    assert "limit of 600" not in body["detail"] and stored(client) == before
    # The stiffness that makes the contact step fine is the field to change, not the net's size.
    assert body["field"] == "contact.stiffness" and "times finer than at its default" in body["detail"], body
    # Beyond the library's limit (caught while validating) is the same kind of problem as beyond the service's.
    assert body["type"].endswith("/work-limit") and body["title"] == "Beyond the work limits", body
    assert body["errors"][0]["type"] == "work_limit"
    if estimate.status_code == 200:
        assert estimate.json()["within_limits"] is False


@pytest.mark.parametrize("knots", [25, 1000])
def test_a_net_above_either_tiers_bound_is_the_same_work_limit_problem(client, knots):
    """25 knots per side (above this service's 21, within the library's bound) and 1000 (above both): one kind,
    one title and one message; 1000 answered "Invalid input" (kind invalid-input)."""
    body = assert_problem(client.post("/v1/simulations", json={"net": {"knots_per_side": knots}}), 422,
                          "net.knots_per_side")
    assert body["type"].endswith("/work-limit") and body["title"] == "Beyond the work limits", body
    assert "above this service's limit; allowed: 2 to 21" in body["detail"]
    assert body["errors"][0]["type"] == "work_limit"


def test_a_value_below_a_narrowed_bound_stays_invalid_input(client):
    body = assert_problem(client.post("/v1/simulations", json={"net": {"knots_per_side": 1}}), 422,
                          "net.knots_per_side")
    assert body["type"].endswith("/invalid-input") and "below the smallest value" in body["detail"], body


def test_unstable_step_is_422_before_queueing(client, settings):
    before, messages = stored(client), queued_messages(settings)
    scenario = {"numerics": {"time_step": 1e-3, "output_interval": 1e-3, "auto_step": False}}
    body = assert_problem(client.post("/v1/simulations", json=scenario), 422, None)
    # The library checks the step in the numerics section's validator, so the path may stop at the section.
    assert body["field"] in ("numerics", "numerics.time_step")
    assert "time_step" in body["detail"] and "stability limit" in body["detail"]
    assert stored(client) == before and queued_messages(settings) == messages


def test_malformed_json_and_oversized_body(client, settings):
    before = stored(client)
    assert_problem(
        client.post("/v1/simulations", content=b"{not json", headers={"content-type": "application/json"}),
        422,
        "(body)",
    )
    huge = b'{"engine": "mass_spring", "pad": "' + b"x" * (settings.max_request_bytes + 1) + b'"}'
    assert_problem(
        client.post("/v1/simulations", content=huge, headers={"content-type": "application/json"}), 413, None
    )
    assert stored(client) == before


def test_submission_is_stored_and_queued(client, settings):
    before, messages = stored(client), queued_messages(settings)
    response = client.post("/v1/simulations", json={"bullets": {"speed": 12.5}, "net": {"material": "zylon"}})
    assert response.status_code == 202
    simulation_id = response.json()["id"]
    assert response.headers["location"] == f"/v1/simulations/{simulation_id}"
    assert stored(client) == before + 1 and queued_messages(settings) == messages + 1
    body = client.get(f"/v1/simulations/{simulation_id}").json()
    assert body["status"] == "queued" and body["metrics"] is None and body["progress"] == 0.0
    assert body["inputs"]["speed"] == 12.5 and body["inputs"]["material"] == "zylon"
    assert body["scenario"]["bullets"]["speed"] == 12.5
    # Not run yet: no outputs.
    assert_problem(client.get(f"/v1/simulations/{simulation_id}/timeseries"), 409, None)
    # Cancelling a queued job, twice (idempotent).
    assert client.delete(f"/v1/simulations/{simulation_id}").json()["status"] == "cancelled"
    assert client.delete(f"/v1/simulations/{simulation_id}").json()["status"] == "cancelled"


def test_listing_filters_sorts_and_pages(client):
    for speed in (5.0, 7.0, 9.0, 11.0):
        assert client.post("/v1/simulations", json={"bullets": {"speed": speed}}).status_code == 202
    page = client.get("/v1/simulations", params={"speed_min": 6, "speed_max": 10, "sort": "-speed", "limit": 1}).json()
    assert page["total"] == 2 and page["limit"] == 1
    assert [item["inputs"]["speed"] for item in page["items"]] == [9.0]
    following = client.get(page["next"]).json()
    assert [item["inputs"]["speed"] for item in following["items"]] == [7.0] and following["next"] is None
    kevlar = client.get("/v1/simulations", params={"material": "kevlar", "status": "queued"}).json()
    assert kevlar["total"] >= 4
    assert_problem(client.get("/v1/simulations", params={"sort": "colour"}), 422, "sort")
    assert_problem(client.get("/v1/simulations", params={"sort": "--max_area"}), 422, "sort")  # one sign only
    assert_problem(client.get("/v1/simulations", params={"speed_min": "fast"}), 422, "speed_min")
    assert_problem(client.get("/v1/simulations", params={"limit": 100_000}), 422, "limit")
    assert_problem(client.get("/v1/simulations", params={"colour": "red"}), 422, "colour")


def test_unknown_simulation_is_404(client):
    assert_problem(client.get("/v1/simulations/no-such-id"), 404, "id")
    assert_problem(client.delete("/v1/simulations/no-such-id"), 404, "id")
    assert_problem(client.get("/v1/nothing-here"), 404, None)


def test_materials_health_and_docs(client):
    materials = client.get("/v1/materials").json()
    assert {item["name"] for item in materials["items"]} == {"spectra", "kevlar", "zylon", "carbon_fibre"}
    kevlar = next(item for item in materials["items"] if item["name"] == "kevlar")
    assert kevlar["youngs_modulus"] == 130e9 and kevlar["density"] == 1440.0
    health = client.get("/v1/health")
    body = health.json()
    assert body["database"]["ok"] and body["broker"]["ok"] and body["mode"] == "embedded"
    # No worker runs in this module: with jobs queued by the tests above, that is a 503 naming the workers.
    assert health.status_code == (503 if body["queue"]["queued"] else 200)
    assert body["workers"]["live"] == 0
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/v1/simulations",
        "/v1/simulations/{simulation_id}",
        "/v1/simulations/{simulation_id}/timeseries",
        "/v1/simulations/{simulation_id}/snapshots",
        "/v1/materials",
        "/v1/health",
    ):
        assert path in paths


def test_health_reports_an_unreachable_broker(settings):
    broken = settings.model_copy(update={"broker_url": "redis://127.0.0.1:1/0"})
    with TestClient(create_app(broken)) as client:
        response = client.get("/v1/health")
    assert response.status_code == 503
    assert response.json()["database"]["ok"] and not response.json()["broker"]["ok"]


def test_an_unreachable_database_is_503_problem(settings):
    down = settings.model_copy(update={"database_url": "postgresql+psycopg://postgres@127.0.0.1:1/none"})
    with TestClient(create_app(down), raise_server_exceptions=False) as client:
        assert_problem(client.get("/v1/simulations"), 503, None)
        assert_problem(client.post("/v1/simulations", json={}), 503, None)
        health = client.get("/v1/health")
    assert health.status_code == 503 and not health.json()["database"]["ok"]


def test_a_target_around_the_folded_net_is_422_before_queueing(client, settings):
    """A 20 m sphere 1 mm from the net gun was accepted and failed when its run started; it is refused at
    submission, naming approach.target_distance, with nothing stored or queued."""
    before, messages = stored(client), queued_messages(settings)
    scenario = {"target": {"shape": "sphere", "radius": 20.0}, "approach": {"target_distance": 0.001}}
    body = assert_problem(client.post("/v1/simulations", json=scenario), 422, "approach.target_distance")
    assert "the folded net starts inside the target" in body["detail"]
    assert stored(client) == before and queued_messages(settings) == messages
