"""The OpenAPI document as a contract (issue 11): operation ids ``resource-action``, every success typed,
every error a problem+json ``ProblemDocument``, examples from ``examples/``, the service's own bounds; and
the bodies the API answers match it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.api.schemas import HealthResponse, ProblemDocument, ReadinessResponse, ResultsPage
from tests.service.conftest import migrated_settings

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = migrated_settings(tmp_path_factory.mktemp("contract"), queue="tethernet-contract", max_knots_per_side=25)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def document(client) -> dict:
    return client.get("/openapi.json").json()


def operations(document):
    for path, item in document["paths"].items():
        for method, operation in item.items():
            yield path, method, operation


def test_operation_ids_are_resource_action_and_unique(document):
    ids = [operation["operationId"] for _, _, operation in operations(document)]
    assert len(ids) >= 14 and len(set(ids)) == len(ids)
    for identifier in ids:
        assert re.fullmatch(r"[a-z]+-[a-z]+(-[a-z]+)*", identifier), identifier
    assert {"simulations-create", "simulations-list", "simulations-get", "simulations-cancel",
            "simulations-timeseries", "simulations-snapshots", "materials-list", "campaigns-create",
            "campaigns-list", "campaigns-get", "campaigns-cancel", "campaigns-results",
            "campaigns-sensitivity", "health-get", "health-ready"} <= set(ids)


def test_every_success_has_a_schema_and_every_error_is_a_problem(document):
    schemas = document["components"]["schemas"]
    assert "HTTPValidationError" not in schemas and "ProblemDocument" in schemas
    for path, method, operation in operations(document):
        responses = operation["responses"]
        successes = [status for status in responses if status.startswith("2")]
        assert successes, (method, path)
        for status in successes:
            if status == "204":  # no content (a purge)
                assert "content" not in responses[status], (method, path)
                continue
            schema = responses[status]["content"]["application/json"]["schema"]
            assert "$ref" in schema, (method, path, schema)
        assert {"422", "503"} <= set(responses)
        if "{" in path:
            assert "404" in responses
        if "requestBody" in operation:
            assert {"413", "415"} <= set(responses)
        for status, response in responses.items():
            if int(status) >= 400 and operation["operationId"] not in ("health-get", "health-ready"):
                assert list(response["content"]) == ["application/problem+json"], (method, path, status)
                assert response["content"]["application/problem+json"]["schema"]["$ref"].endswith(
                    "/ProblemDocument"
                )


def test_metrics_and_outputs_are_typed(document):
    schemas = document["components"]["schemas"]
    metrics = schemas["SimulationSummary"]["properties"]["metrics"]
    assert any(v.get("$ref", "").endswith("/Metrics") for v in metrics["anyOf"])
    assert {"max_area", "deployment_time", "travelling_distance", "effective_period"} <= set(
        schemas["Metrics"]["properties"]
    )
    for name in ("TimeSeries", "Snapshots", "ResultsPage", "Sensitivity", "HealthResponse"):
        assert schemas[name]["properties"], name


def test_request_bodies_carry_the_examples(document):
    for operation_id, name in (("simulations-create", "paper-baseline"), ("campaigns-create", "paper-study")):
        operation = next(op for _, _, op in operations(document) if op["operationId"] == operation_id)
        examples = operation["requestBody"]["content"]["application/json"]["examples"]
        assert examples[name]["value"] == json.loads((EXAMPLES / f"{name}.json").read_text())


def test_the_document_shows_the_services_bounds(document):
    knots = document["components"]["schemas"]["NetConfig"]["properties"]["knots_per_side"]
    assert knots["maximum"] == 25
    listing = document["paths"]["/v1/simulations"]["get"]["parameters"]
    limit = next(p for p in listing if p["name"] == "limit")
    assert limit["schema"]["maximum"] == 500
    # A time series' limit counts its samples (default all): no page size.
    series = document["paths"]["/v1/simulations/{simulation_id}/timeseries"]["get"]["parameters"]
    samples = next(p for p in series if p["name"] == "limit")
    assert all("maximum" not in variant for variant in samples["schema"].get("anyOf", [samples["schema"]]))


def test_answers_match_the_models(client):
    for response in (
        client.get("/v1/simulations/nope"),
        client.get("/v1/simulations", params={"limit": 0}),
        client.post("/v1/simulations", content=b"x=1", headers={"content-type": "application/x-www-form-urlencoded"}),
        client.post("/v1/simulations", json={"bullets": {"speed": -1}}),
    ):
        assert response.headers["content-type"] == "application/problem+json"
        ProblemDocument.model_validate(response.json())
    HealthResponse.model_validate(client.get("/v1/health").json())


def test_readiness_ignores_the_workers_that_health_reports(client):
    """A queued job and no live worker: /v1/health answers 503 (queued jobs cannot run), the API's own
    readiness 200 (it stores and queues what it is sent), each answer matching its model."""
    submitted = client.post("/v1/simulations", json={"net": {"knots_per_side": 3}, "numerics": {"t_end": 0.1}})
    assert submitted.status_code == 202, submitted.text
    health = client.get("/v1/health")
    assert health.status_code == 503 and health.json()["queue"]["queued"] >= 1
    assert not health.json()["workers"]["ok"]
    readiness = client.get("/v1/health/ready")
    assert readiness.status_code == 200, readiness.text
    body = ReadinessResponse.model_validate(readiness.json())
    assert body.status == "ok" and body.database.ok and body.broker.ok


def test_the_engine_is_an_enum_of_the_registry(document):
    """A client (or a fuzzer) reads the engines the service runs from the document; it was a bare string."""
    from sim.engines import ENGINES

    engine = document["components"]["schemas"]["Scenario"]["properties"]["engine"]
    assert engine["enum"] == list(ENGINES) and "mass_spring" in engine["enum"]


def test_the_sensitivity_row_schema_has_the_tables_own_keys():
    """``SensitivityRow`` types the table's own keys (``sim.campaign.sensitivity.TABLE_FIELDS``); every other key
    of a row is a grouping path, so a key added to one and not the other would be typed as a group."""
    from app.api.schemas import SensitivityRow
    from sim.campaign.sensitivity import TABLE_FIELDS

    assert set(SensitivityRow.model_fields) == set(TABLE_FIELDS)


def test_every_filter_of_the_list_is_documented_and_checked_at_its_name(document, client):
    """The list's query model is read by pydantic in one call (``app.api.query_model``) and documented by FastAPI's
    writer for the model: each field a query parameter of ``simulations-list``, each refused at its own name."""
    from app.services.queries import ListQuery

    listing = {p["name"]: p for p in document["paths"]["/v1/simulations"]["get"]["parameters"]}
    assert set(listing) == set(ListQuery.model_fields) and all(p["in"] == "query" for p in listing.values())
    for name in ("speed_min", "peak_contact_force_max", "offset"):
        refused = client.get("/v1/simulations", params={name: "many"})
        assert refused.status_code == 422 and refused.json()["field"] == name, refused.text
    assert client.get("/v1/simulations", params={"speed_min": "1e3", "converged": "true"}).json()["total"] == 0


def test_a_method_not_allowed_names_the_methods_of_its_path(client, document):
    """RFC 9110: a 405 carries ``Allow``. Found by an audit: every 405 said ``Allow:`` with nothing after it
    (the handler read the routes' methods, which FastAPI 0.168's included routers do not have). Each path of the
    document, asked with a method it does not list, names exactly the methods it does."""
    asked = 0
    for path, item in document["paths"].items():
        url = re.sub(r"\{[^}]+\}", "x", path)
        listed = {method.upper() for method in item}
        unlisted = next(m for m in ("PUT", "PATCH", "DELETE", "POST") if m not in listed)
        response = client.request(unlisted, url)
        assert response.status_code == 405, (unlisted, url, response.text[:200])
        assert set(response.headers["allow"].split(", ")) == listed | ({"HEAD"} if "GET" in listed else set()), (
            url, response.headers["allow"])
        asked += 1
    assert asked >= 14


def test_a_get_route_answers_head_with_the_gets_status_and_headers(client, document):
    """RFC 9110: a general-purpose server answers HEAD wherever it answers GET. An audit's finding: every HEAD was
    a 405 (a load balancer's HEAD /v1/health included)."""
    asked = 0
    for path, item in document["paths"].items():
        if "get" not in item:
            continue
        url = re.sub(r"\{[^}]+\}", "x", path)
        got, head = client.get(url), client.head(url)
        assert head.status_code == got.status_code and head.content == b"", (url, head.status_code)
        assert head.headers["content-type"] == got.headers["content-type"], url
        # The length of what GET would send (health's ages change between the two calls: not compared).
        assert ("content-length" in head.headers) == ("content-length" in got.headers), url
        asked += 1
    assert asked >= 10


@pytest.mark.parametrize(("path", "values"), [
    ("approach.net_gun_offset", [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    ("net", [{"knots_per_side": 5}, {"knots_per_side": 7}]),
])
def test_a_campaigns_results_rows_match_their_model_whatever_the_inputs(client, path, values):
    """Found by an audit (and by schemathesis): a varied vector is a list in a results row and a whole section
    an object, which the model's items did not allow, so the answer broke the OpenAPI document."""
    spec = {"name": "vectors", "base": {"numerics": {"t_end": 0.2}},
            "design": {"kind": "grid", "parameters": {path: values}}}
    submitted = client.post("/v1/campaigns", json=spec)
    assert submitted.status_code == 202, submitted.text
    page = client.get(f"{submitted.headers['location']}/results")
    assert page.status_code == 200, page.text
    items = ResultsPage.model_validate(page.json()).items
    assert [type(item[path]) for item in items] == [type(values[0])] * 2
    assert items[0][path] != items[1][path]
