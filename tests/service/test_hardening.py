"""Hardening of the service's edge (issue 11): CSV cells that a spreadsheet would run are neutralised, only
the dashboard's assets are served, the pages send security headers, the Host header is checked, and error
bodies never carry a driver's message."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.core.config import Settings
from sim.campaign.results import csv_safe, write_csv
from tests.service.conftest import migrated_settings

INJECTION = "=1+2+cmd|' /C calc'!A0"


@pytest.fixture(scope="module")
def settings(tmp_path_factory) -> Settings:
    return migrated_settings(tmp_path_factory.mktemp("hardening"), queue="tethernet-hardening")


@pytest.fixture(scope="module")
def client(settings):
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.mark.parametrize("text", [INJECTION, "+1", "-2+3", "@SUM(A1)", "\t=1", "\r=1"])
def test_csv_safe_neutralises_formulas(text):
    assert csv_safe(text) == "'" + text


@pytest.mark.parametrize("value", ["kevlar", "1e-3", -0.25, 3, None, "a=b"])
def test_csv_safe_keeps_plain_cells(value):
    assert csv_safe(value) == ("" if value is None else value)


def test_the_library_csv_writer_neutralises_formulas(tmp_path):
    path = tmp_path / "results.csv"
    write_csv(str(path), [{"net.material": INJECTION, "max_area": -1.5}])
    row = next(csv.DictReader(path.open()))
    assert row["net.material"] == "'" + INJECTION and row["max_area"] == "-1.5"


def test_the_results_csv_of_a_campaign_neutralises_formulas(client):
    custom = {"name": INJECTION, "youngs_modulus": 1e11, "density": 1400.0, "tensile_strength": 3e9,
              "elongation_at_break": 0.03}
    spec = {"name": "injection", "design": {"kind": "grid", "parameters": {"net.material": [custom, "kevlar"]}}}
    response = client.post("/v1/campaigns", json=spec)
    assert response.status_code == 202, response.text
    text = client.get(f"/v1/campaigns/{response.json()['id']}/results", params={"format": "csv"}).text
    cells = [cell for row in csv.reader(io.StringIO(text)) for cell in row]
    assert "'" + INJECTION in cells
    assert not any(cell.startswith(("=", "+", "@")) for cell in cells)


@pytest.mark.parametrize(
    "path",
    ["/dashboard/static/__init__.py", "/dashboard/static/vendor/README.md", "/dashboard/static/__pycache__/x.pyc",
     "/dashboard/static/../__init__.py", "/dashboard/static/css/"],
)
def test_only_the_dashboards_assets_are_served(client, path):
    assert client.get(path).status_code == 404


def test_the_assets_are_served(client):
    for path in ("/dashboard/static/css/dashboard.css", "/dashboard/static/js/common.js"):
        response = client.get(path)
        assert response.status_code == 200 and response.content


def test_pages_send_security_headers(client):
    for path in ("/dashboard/", "/dashboard/campaigns/", "/v1/simulations", "/v1/nothing"):
        response = client.get(path)
        assert response.headers["x-content-type-options"] == "nosniff"
        assert response.headers["x-frame-options"] == "DENY"
        assert response.headers["referrer-policy"] == "same-origin"
    csp = client.get("/dashboard/").headers["content-security-policy"]
    assert "default-src 'self'" in csp and "script-src 'self'" in csp and "frame-ancestors 'none'" in csp
    assert "unsafe-inline" not in csp.split("script-src", 1)[1].split(";", 1)[0]


def test_the_host_header_is_checked(settings):
    strict = settings.model_copy(update={"allowed_hosts": ["localhost", "127.0.0.1"]})
    with TestClient(create_app(strict), base_url="http://127.0.0.1") as local:
        assert local.get("/v1/materials").status_code == 200
        assert local.get("/v1/materials", headers={"host": "localhost:8000"}).status_code == 200
        assert local.get("/v1/materials", headers={"host": "evil.example"}).status_code == 400


def test_allowed_hosts_read_comma_separated(monkeypatch):
    monkeypatch.setenv("TETHERNET_ALLOWED_HOSTS", "api.example.org, *.internal")
    assert Settings().allowed_hosts == ["api.example.org", "*.internal"]
    monkeypatch.delenv("TETHERNET_ALLOWED_HOSTS")
    assert Settings().allowed_hosts == ["localhost", "127.0.0.1"]


def test_errors_never_carry_a_drivers_message(settings):
    down = settings.model_copy(update={"database_url": "postgresql+psycopg://secret-user@127.0.0.1:1/none"})
    with TestClient(create_app(down), raise_server_exceptions=False) as client:
        for response in (client.get("/v1/simulations"), client.post("/v1/simulations", json={}),
                         client.get("/v1/campaigns")):
            assert response.status_code == 503
            assert "127.0.0.1" not in response.text and "secret-user" not in response.text
            assert ":1" not in response.json()["detail"]


def test_a_refused_host_gets_a_problem_document_with_the_security_headers(settings):
    strict = settings.model_copy(update={"allowed_hosts": ["localhost", "*.example.org"]})
    with TestClient(create_app(strict), base_url="http://api.example.org") as client:
        assert client.get("/v1/materials").status_code == 200
        refused = client.get("/v1/materials", headers={"host": "evil.example:8000"})
        assert refused.status_code == 400
        assert refused.headers["content-type"] == "application/problem+json"
        assert refused.json()["type"].endswith("invalid-host") and "evil.example" in refused.json()["detail"]
        assert refused.headers["x-content-type-options"] == "nosniff"


def test_an_unexpected_error_answers_500_with_the_security_headers(settings):
    app = create_app(settings)

    @app.get("/v1/boom")
    def boom():
        raise RuntimeError("a bug")

    with TestClient(app, raise_server_exceptions=False) as client:
        response = client.get("/v1/boom")
    assert response.status_code == 500
    assert response.headers["content-type"] == "application/problem+json"
    assert response.headers["x-frame-options"] == "DENY" and response.headers["x-content-type-options"] == "nosniff"


def test_the_embedded_files_urls_follow_the_data_directory(tmp_path, monkeypatch):
    """The URLs of the embedded files are resolved once per data directory (a path's resolution is a system call per
    component, asked on every request): a relative data directory is still the working directory's when the URL is
    asked, and a copy of the settings with another directory names that one."""
    first, second = tmp_path / "one", tmp_path / "two"
    for folder in (first, second):
        (folder / "data").mkdir(parents=True)
    monkeypatch.chdir(first)
    relative = Settings(data_dir=Path("data"))
    assert relative.resolved_database_url == f"sqlite:///{first / 'data' / 'tethernet.sqlite'}"
    monkeypatch.chdir(second)
    assert relative.resolved_database_url == f"sqlite:///{second / 'data' / 'tethernet.sqlite'}"
    assert relative.resolved_broker_url == f"sqla+sqlite:///{second / 'data' / 'broker.sqlite'}"
    moved = relative.model_copy(update={"data_dir": first / "data"})
    assert moved.resolved_database_url == f"sqlite:///{first / 'data' / 'tethernet.sqlite'}"
