"""No input reaches a 500 (issue 11): the inputs a schema-driven fuzzer and hand-made requests found, each
answered 4xx problem+json naming the field, nothing stored or queued; on the embedded SQLite database and
on PostgreSQL (marked integration). Also: one limit, one message (the model's bound and the service's)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from tests.conftest import run_coroutine
from tests.service.conftest import DATABASES, migrated_settings

PROBLEM = "application/problem+json"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module", params=DATABASES)
def client(request, tmp_path_factory):
    """A test client of the app on a migrated database (``client.app.state.settings`` says which)."""
    data_dir = tmp_path_factory.mktemp(f"inputs-{request.param}")
    if request.param == "postgresql":
        from tests.service.conftest import postgres_database

        context = postgres_database()
        database_url = context.__enter__()
        request.addfinalizer(lambda: context.__exit__(None, None, None))
    else:
        database_url = None
    settings = migrated_settings(
        data_dir, database_url=database_url, queue="tethernet-inputs", max_knots_per_side=21, max_t_end=10.0
    )
    with TestClient(create_app(settings), raise_server_exceptions=False) as test_client:
        yield test_client


def counts(client) -> tuple[int, int]:
    return client.get("/v1/simulations").json()["total"], client.get("/v1/campaigns").json()["total"]


def problem(response, status: int, field: str | None = None) -> dict:
    assert response.status_code == status, response.text[:500]
    assert response.headers["content-type"] == PROBLEM
    body = response.json()
    assert body["status"] == status and body["title"] and body["detail"]
    if field is not None:
        assert body["field"] == field, body
        assert body["detail"].startswith(f"{field}: ")
    return body


@pytest.mark.parametrize("path", ["/v1/simulations", "/v1/campaigns", "/v1/estimates/simulation"])
@pytest.mark.parametrize("content_type", ["application/x-www-form-urlencoded", "text/plain", "text/csv", None])
def test_a_body_that_is_not_json_is_415(client, path, content_type):
    """curl -d @file sends a form; the scenario in it is not read as JSON. A body of no type (an audit's finding)
    was read as bytes and answered 422 "(body): Input should be a valid dictionary" for a valid JSON object."""
    before = counts(client)
    name = "paper-study.json" if path == "/v1/campaigns" else "paper-baseline.json"
    headers = {} if content_type is None else {"content-type": content_type}
    request = client.build_request("POST", path, content=(EXAMPLES / name).read_bytes(), headers=headers)
    assert ("content-type" in request.headers) == (content_type is not None)
    body = problem(client.send(request), 415)
    assert "application/json" in body["detail"]
    assert counts(client) == before


NON_FINITE = ["NaN", "Infinity", "-Infinity", "1e309", "-1e400"]


@pytest.mark.parametrize("literal", NON_FINITE)
@pytest.mark.parametrize(
    ("template", "field"),
    [
        ('{"bullets": {"speed": %s}}', "bullets.speed"),
        ('{"net": {"damping_coefficient": %s}}', "net.damping_coefficient"),
        ('{"approach": {"net_gun_offset": [%s, 0, 0]}}', "approach.net_gun_offset.0"),
        ('{"perturbations": {"constant_acceleration": [0, %s, 0]}}', "perturbations.constant_acceleration.1"),
        (
            '{"orbit": {"state_vector": {"position": [7e6, 0, %s], "velocity": [0, 7500, 0]}}}',
            "orbit.state_vector.position.2",
        ),
        (
            '{"orbit": {"state_vector": {"position": [7e6, 0, 0], "velocity": [0, %s, 0]}}}',
            "orbit.state_vector.velocity.1",
        ),
    ],
)
def test_non_finite_numbers_are_422_naming_the_field(client, template, field, literal):
    before = counts(client)
    problem(client.post("/v1/simulations", content=template % literal, headers=JSON), 422, field)
    assert counts(client) == before


@pytest.mark.parametrize("literal", NON_FINITE[:2])
def test_non_finite_numbers_in_a_campaign_are_422(client, literal):
    spec = '{"name": "x", "base": {"bullets": {"mass": %s}}, "design": {"kind": "grid", "parameters": ' \
        '{"bullets.speed": [10, 12]}}}'
    before = counts(client)
    problem(client.post("/v1/campaigns", content=spec % literal, headers=JSON), 422, "base.bullets.mass")
    assert counts(client) == before


UNDRAWABLE = [  # a sampled design whose spans exceed the floats: each used to answer 500 (an audit's finding)
    ({"kind": "latin_hypercube", "samples": 2, "ranges": {"net.knots_per_side": [-1e308, 1e308]}},
     "design.ranges.net.knots_per_side"),
    ({"kind": "monte_carlo", "samples": 2,
      "distributions": {"bullets.speed": {"uniform": {"low": -1e308, "high": 1e308}}}},
     "design.distributions.bullets.speed"),
    ({"kind": "monte_carlo", "samples": 20,
      "distributions": {"net.knots_per_side": {"normal": {"mean": 1.7e308, "std": 1e308}}}},
     "design.distributions.net.knots_per_side"),
    ({"kind": "monte_carlo", "samples": 2, "distributions": {
        "bullets.speed": {"truncated_normal": {"mean": 0, "std": 1e-300, "low": 1e300, "high": 1e301}}}},
     "design.distributions.bullets.speed"),
]


@pytest.mark.parametrize(("design", "field"), UNDRAWABLE)
def test_a_design_that_cannot_be_drawn_is_422_naming_its_field_and_range(client, design, field):
    """Refused at submission (nothing stored); its estimate answers 200, not within the limits, the same problem
    listed (the estimate's contract: what would be refused, and why)."""
    before = counts(client)
    body = problem(client.post("/v1/campaigns", json={"name": "x", "design": design}), 422, field)
    assert "cannot be sampled" in body["detail"] and "allowed range" in body["detail"], body["detail"]
    assert counts(client) == before
    estimate = client.post("/v1/estimates/campaign", json={"name": "x", "design": design})
    assert estimate.status_code == 200, estimate.text[:500]
    assert not estimate.json()["within_limits"]
    assert [(p["field"], "cannot be sampled" in p["message"]) for p in estimate.json()["problems"]] == [(field, True)]


@pytest.mark.parametrize(
    ("scenario", "field"),
    [
        (
            {"orbit": {"state_vector": {"position": [7e6, 0, 0], "velocity": [0, 1e300, 0]}}},
            "orbit.state_vector.velocity.1",
        ),
        (
            {"orbit": {"state_vector": {"position": [1e300, 0, 0], "velocity": [0, 7500, 0]}}},
            "orbit.state_vector.position.0",
        ),
        ({"approach": {"net_gun_offset": [0, 0, -1e6]}}, "approach.net_gun_offset.2"),
        ({"bullets": {"mass": 5e-324}}, "bullets.mass"),
        ({"bullets": {"mass": 1e-300}}, "bullets.mass"),
        ({"net": {"mesh_length": 5e-324}}, "net.mesh_length"),
        ({"net": {"mesh_length": 1e-300}}, "net.mesh_length"),
    ],
)
def test_vectors_are_bounded_and_tiny_magnitudes_name_their_field(client, scenario, field):
    before = counts(client)
    problem(client.post("/v1/simulations", json=scenario), 422, field)
    assert counts(client) == before


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('{"net": {"material": "\\ud800"}}', "net.material"),
        ('{"net": {"material": {"name": "x\\udfff", "youngs_modulus": 1e11, "density": 1000, '
         '"tensile_strength": 1e9, "elongation_at_break": 0.02}}}', "net.material.name"),
        ('{"net": {"material": "kev\\u0000lar"}}', "net.material"),
        ('{"net": {"material": {"name": "a\\u0000b", "youngs_modulus": 1e11, "density": 1000, '
         '"tensile_strength": 1e9, "elongation_at_break": 0.02}}}', "net.material.name"),
        ('{"bullets": {"sp\\u0000eed": 3}}', "bullets.(key)"),
    ],
)
def test_unstorable_strings_are_422_naming_the_field(client, text, field):
    before = counts(client)
    problem(client.post("/v1/simulations", content=text, headers=JSON), 422, field)
    assert counts(client) == before


@pytest.mark.parametrize("value", ["nan", "inf", "-Infinity", "1e309"])
def test_non_finite_filters_are_422(client, value):
    problem(client.get("/v1/simulations", params={"speed_min": value}), 422, "speed_min")


def test_nul_in_the_path_or_the_query_is_422(client):
    problem(client.get("/v1/simulations", params={"material": "kev\x00lar"}), 422, "material")
    problem(client.get("/v1/simulations/ab%00cd"), 422, "(path)")
    problem(client.get("/v1/campaigns", params={"name": "\x00"}), 422, "name")


@pytest.mark.parametrize(
    "url",
    [
        "/v1/simulations?offset=9223372036854775808",
        "/v1/simulations?offset=1000000001",
        "/v1/campaigns?offset=9223372036854775808",
    ],
)
def test_huge_offsets_are_422(client, url):
    body = problem(client.get(url), 422, "offset")
    assert "1000000000" in body["detail"]


def test_a_damping_beyond_any_explicit_step_is_422_at_the_damping(client):
    """Found by the fuzzer (CI, twenty-sixth session): 1 kg/m^3 cables with a 9,999 N s/m damping coefficient put
    the highest mode's damping ratio at 1.3e7, whose stable steps lie below the stability search's smallest
    candidate; the limit read 0 s and the step's division by it answered 500 (ZeroDivisionError)."""
    scenario = {"net": {"damping_coefficient": 9999.0, "material": {
        "name": "custom", "density": 1.0000000000000002, "youngs_modulus": 2e6, "tensile_strength": 1e9,
        "elongation_at_break": 0.1}}}
    before = counts(client)
    body = problem(client.post("/v1/simulations", json=scenario), 422, "net.damping_coefficient")
    assert "leaves no explicit step" in body["detail"]
    assert counts(client) == before


@pytest.mark.parametrize(("url", "field", "span"), [
    ("/v1/simulations?offset=-1", "offset", "0 to 1000000000"),
    ("/v1/campaigns?offset=-1", "offset", "0 to 1000000000"),
    ("/v1/campaigns/x/results?offset=-1", "offset", "0 to 1000000000"),
    ("/v1/simulations/x/timeseries?offset=-1", "offset", "at least 0"),
    ("/v1/simulations/x/timeseries?limit=0", "limit", "at least 1"),
])
def test_a_parameter_beyond_a_bound_is_told_its_whole_range(client, url, field, span):
    """An audit's finding: a query parameter's 422 named only the bound crossed ("greater than or equal to 0"),
    where a body's field names its whole range."""
    body = problem(client.get(url), 422, field)
    assert body["detail"].endswith(f"; allowed: {span}"), body["detail"]


def test_the_echo_of_an_input_is_short_and_encodable(client):
    long_name = "z" * 200_000
    response = client.post("/v1/simulations", json={"net": {"material": long_name}})
    body = problem(response, 422, "net.material")
    assert len(response.content) < 5_000
    assert all(len(item.get("input", "")) <= 80 for item in body["errors"])
    material = {"name": "x" * 65, **{f"k{i}": i for i in range(500)}}
    many = client.post("/v1/simulations", json={"net": {"material": material}})
    assert problem(many, 422)["errors"] and len(many.content) < 20_000


def test_chunked_bodies_are_held_to_the_size_limit(client):
    """A body with no Content-Length (chunked transfer) is counted as it streams: 413, and a small one passes."""

    def chunks():
        yield b'{"engine": "mass_spring", "pad": "'
        for _ in range(100):  # 6.4 MB; the limit is 1 MB
            yield b"x" * 65_536
        yield b'"}'

    before = counts(client)
    response = client.post("/v1/simulations", content=chunks(), headers=JSON)
    problem(response, 413)
    assert len(response.content) < 2_000
    assert counts(client) == before
    small = client.post("/v1/simulations", content=iter([b'{"bullets": ', b'{"speed": -1}}']), headers=JSON)
    problem(small, 422, "bullets.speed")


def test_the_guard_stops_reading_a_chunked_body_at_the_limit():
    """At the ASGI level (the test client reads a body whole before the app sees it): the guard asks for no
    chunk after the one that passes the limit, and the app behind it is never called."""

    from app.api.guard import RequestGuard

    received, sent, called = [], [], []

    async def app(scope, receive, send):
        called.append(scope)

    async def receive():
        received.append(1)
        return {"type": "http.request", "body": b"x" * 65_536, "more_body": True}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "method": "POST", "path": "/v1/simulations", "query_string": b"",
             "headers": [(b"content-type", b"application/json"), (b"transfer-encoding", b"chunked")]}
    run_coroutine(RequestGuard(app, max_bytes=1_000_000)(scope, receive, send))
    assert sent[0]["status"] == 413 and not called
    assert len(received) == 1_000_000 // 65_536 + 1


# ----------------------------------------------------------------------------- one limit, one message


@pytest.mark.parametrize(
    ("scenario", "field", "words"),
    [
        ({"net": {"knots_per_side": 1000}}, "net.knots_per_side", "allowed: 2 to 21"),
        ({"net": {"knots_per_side": 40, "mesh_length": 0.1}}, "net.knots_per_side", "allowed: 2 to 21"),
        ({"net": {"knots_per_side": 22}}, "net.knots_per_side", "allowed: 2 to 21"),
        ({"net": {"segments_per_cable": 9}}, "net.segments_per_cable", "allowed: 1 to 4"),
        ({"net": {"segments_per_cable": 5}}, "net.segments_per_cable", "allowed: 1 to 4"),
        ({"numerics": {"t_end": 100.0}}, "numerics.t_end", "allowed: (0, 10] s"),
        ({"numerics": {"t_end": 12.0}}, "numerics.t_end", "allowed: (0, 10] s"),
        ({"numerics": {"snapshot_count": 10_000}}, "numerics.snapshot_count", "allowed: 0 to 200"),
        ({"numerics": {"snapshot_count": 300}}, "numerics.snapshot_count", "allowed: 0 to 200"),
    ],
)
def test_the_model_and_the_service_answer_one_range(client, scenario, field, words):
    body = problem(client.post("/v1/simulations", json=scenario), 422, field)
    assert words in body["detail"]


@pytest.mark.parametrize("knots", [1000, 22])
def test_a_campaign_member_beyond_a_narrowed_bound_answers_the_same_range(client, knots):
    spec = {"name": "too-big", "design": {"kind": "grid", "parameters": {"net.knots_per_side": [5, knots]}}}
    body = problem(client.post("/v1/campaigns", json=spec), 422)
    assert body["field"] == "design.parameters.net.knots_per_side[1]"
    assert "allowed: 2 to 21" in body["detail"] and "(member 1)" in body["detail"]


@pytest.mark.parametrize("path", ["/v1/simulations", "/v1/campaigns"])
@pytest.mark.parametrize("limit", [100_000, 5000, 10**30, 0, -1, -(10**30)])
def test_page_sizes_answer_one_range(client, path, limit):
    body = problem(client.get(path, params={"limit": limit}), 422, "limit")
    assert "allowed: 1 to 500" in body["detail"]


@pytest.mark.parametrize("format", ["json", "csv", "parquet"])
def test_a_campaigns_results_page_below_one_answers_the_range(client, format):
    # Only JSON pages are capped (CSV and Parquet give every row), but a page of 0 or fewer rows is refused in
    # every format, with the range, as the schema's minimum says.
    spec = {"name": "pages", "design": {"kind": "grid", "parameters": {"bullets.speed": [8.0, 9.0]}}}
    created = client.post("/v1/campaigns", json=spec)
    assert created.status_code == 202, created.text
    path = f"/v1/campaigns/{created.json()['id']}/results"
    body = problem(client.get(path, params={"format": format, "limit": 0}), 422, "limit")
    assert "allowed: 1 to 500" in body["detail"]


def test_a_run_beyond_the_library_work_limit_names_a_field(client):
    # About 1,300 estimated core-seconds, above the library's 600 (sim.limits.MAX_CORE_SECONDS): refused by the
    # model, naming the engine's most effective field, not (body).
    scenario = {"net": {"knots_per_side": 31, "segments_per_cable": 4}, "numerics": {"t_end": 30.0}}
    body = problem(client.post("/v1/simulations", json=scenario), 422)
    assert body["field"] == "net.knots_per_side"
    assert "core-seconds" in body["detail"]


def test_the_examples_are_accepted(client):
    for name, path in (("paper-baseline.json", "/v1/simulations"), ("paper-study.json", "/v1/campaigns")):
        response = client.post(path, content=(EXAMPLES / name).read_bytes(), headers=JSON)
        assert response.status_code == 202, response.text[:300]
        # curl --json sends this content type; so do clients that add a charset.
        response = client.post(
            path, content=(EXAMPLES / name).read_bytes(), headers={"content-type": "application/json; charset=utf-8"}
        )
        assert response.status_code == 202
    assert json.loads((EXAMPLES / "paper-baseline.json").read_text())


def test_every_stored_scenario_is_valid_json_for_sql(client):
    """Last in this module, after every refused input above: the whole scenario column reads as JSON in SQL
    (a stored NaN made it unreadable for the whole table), and every submission of the module is there."""
    from sqlalchemy import text

    from app.db.session import engine_for

    assert client.post("/v1/simulations", json={"approach": {"net_gun_offset": [0.5, -0.25, 1e-3]}}).status_code == 202
    url = client.app.state.settings.resolved_database_url
    with engine_for(url).connect() as connection:
        total = connection.execute(text("SELECT count(*) FROM simulations")).scalar_one()
        if url.startswith("sqlite"):
            readable = connection.execute(
                text("SELECT count(*) FROM simulations WHERE json_valid(scenario) AND json_extract(scenario, "
                     "'$.engine') IS NOT NULL")
            ).scalar_one()
        else:
            readable = connection.execute(
                text("SELECT count(*) FROM simulations WHERE (scenario::jsonb ->> 'engine') IS NOT NULL")
            ).scalar_one()
    assert total > 0 and readable == total
