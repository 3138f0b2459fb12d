"""Purge (``DELETE ...?purge=true``) removes a finished run with its outputs, or a finished campaign with
its members, while plain ``DELETE`` keeps meaning cancel; campaign members stay out of the simulations
list unless asked for. In process, on migrated SQLite and PostgreSQL databases, no worker."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.api.main import create_app
from app.core.config import Settings
from app.db.models import Campaign, Simulation, SimulationOutput
from app.db.session import session_scope
from tests.service.conftest import DATABASES, migrated_settings
from tests.service.test_access import CAMPAIGN, succeeded_with_outputs


@pytest.fixture(scope="module", params=DATABASES)
def settings(request, tmp_path_factory) -> Settings:
    extra = {"database_url": request.getfixturevalue("postgres_url")} if request.param == "postgresql" else {}
    # auth open: the PostgreSQL database is shared with keyed tests
    return migrated_settings(tmp_path_factory.mktemp("purge"), queue=f"tethernet-purge-{request.param}", auth="open",
                             **extra)


@pytest.fixture(scope="module")
def client(settings):
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def count(settings, model, *where) -> int:
    with session_scope(settings.resolved_database_url) as session:
        return session.execute(select(func.count()).select_from(model).where(*where)).scalar_one()


def submit(client) -> str:
    response = client.post("/v1/simulations", json={})
    assert response.status_code == 202, response.text
    return response.json()["id"]


def submit_campaign(client) -> dict:
    response = client.post("/v1/campaigns", json=CAMPAIGN)
    assert response.status_code == 202, response.text
    return response.json()


def test_purge_removes_a_finished_run_and_its_outputs(client, settings):
    run = submit(client)
    succeeded_with_outputs(settings, run)
    # Plain DELETE still means cancel: a finished run answers 409 and stays.
    assert client.delete(f"/v1/simulations/{run}").status_code == 409
    assert count(settings, SimulationOutput, SimulationOutput.simulation_id == run) == 1
    response = client.delete(f"/v1/simulations/{run}", params={"purge": "true"})
    assert response.status_code == 204 and response.content == b""
    assert client.get(f"/v1/simulations/{run}").status_code == 404
    assert count(settings, Simulation, Simulation.id == run) == 0
    assert count(settings, SimulationOutput, SimulationOutput.simulation_id == run) == 0
    assert client.delete(f"/v1/simulations/{run}", params={"purge": "true"}).status_code == 404


def test_a_queued_run_is_cancelled_before_it_is_purged(client, settings):
    run = submit(client)
    refused = client.delete(f"/v1/simulations/{run}", params={"purge": "true"})
    assert refused.status_code == 409 and "cancel it first" in refused.json()["detail"]
    assert client.delete(f"/v1/simulations/{run}").json()["status"] == "cancelled"
    assert client.delete(f"/v1/simulations/{run}", params={"purge": "true"}).status_code == 204
    assert count(settings, Simulation, Simulation.id == run) == 0


def test_purge_removes_a_finished_campaign_with_its_members(client, settings):
    campaign = submit_campaign(client)
    members = client.get("/v1/simulations", params={"campaign_id": campaign["id"]}).json()["items"]
    assert len(members) == 2
    succeeded_with_outputs(settings, members[0]["id"])
    # A member alone cannot be purged; nor can a campaign with members still queued.
    member = client.delete(f"/v1/simulations/{members[0]['id']}", params={"purge": "true"})
    assert member.status_code == 409 and campaign["id"] in member.json()["detail"]
    refused = client.delete(f"/v1/campaigns/{campaign['id']}", params={"purge": "true"})
    assert refused.status_code == 409 and "1 member(s) queued or running" in refused.json()["detail"]
    assert client.delete(f"/v1/campaigns/{campaign['id']}").json()["status"] == "cancelled"
    assert client.delete(f"/v1/campaigns/{campaign['id']}", params={"purge": "true"}).status_code == 204
    assert client.get(f"/v1/campaigns/{campaign['id']}").status_code == 404
    assert count(settings, Campaign, Campaign.id == campaign["id"]) == 0
    assert count(settings, Simulation, Simulation.campaign_id == campaign["id"]) == 0
    assert count(settings, SimulationOutput, SimulationOutput.simulation_id == members[0]["id"]) == 0


def test_campaign_members_are_hidden_from_the_list_unless_asked_for(client, settings):
    alone = submit(client)
    campaign = submit_campaign(client)
    default = client.get("/v1/simulations", params={"limit": 500}).json()
    assert alone in {item["id"] for item in default["items"]}
    assert all(item["campaign_id"] is None for item in default["items"])
    everything = client.get("/v1/simulations", params={"include_members": "true", "limit": 500}).json()
    assert default["total"] == count(settings, Simulation, Simulation.campaign_id.is_(None))
    assert everything["total"] == count(settings, Simulation) == default["total"] + count(
        settings, Simulation, Simulation.campaign_id.is_not(None))
    assert sum(item["campaign_id"] == campaign["id"] for item in everything["items"]) == 2
    selected = client.get("/v1/simulations", params={"campaign_id": campaign["id"]}).json()
    assert selected["total"] == 2 and {item["campaign_id"] for item in selected["items"]} == {campaign["id"]}


def test_a_page_of_the_list_reads_only_the_summary_columns(client, settings, statements):
    """The list of runs (what the dashboard polls) reads the columns of its items, not whole rows: the scenario's
    JSON, the stored series' bookkeeping and the worker's lease are read by no item. A page of 20 read as ORM
    objects took 3.5-4.3 ms of CPU on SQLite in process against 0.9-1.4 ms for these columns (twenty-fifth
    session). A succeeded run's page still carries its metrics."""
    finished = submit(client)
    succeeded_with_outputs(settings, finished)
    with session_scope(settings.resolved_database_url) as session:
        session.get(Simulation, finished).metrics = {"max_area": 99.9}
    statements.clear()
    page = client.get("/v1/simulations", params={"limit": 500})
    assert page.status_code == 200
    item = next(item for item in page.json()["items"] if item["id"] == finished)
    assert item["status"] == "succeeded" and item["metrics"] == {"max_area": 99.9}
    reads = [s for s in statements if "FROM simulations" in s and "count(" not in s.lower()]
    assert len(reads) == 1, statements
    read = re.split(r"\sFROM\s", reads[0], maxsplit=1)[0]
    assert set(re.findall(r"simulations\.(\w+)", read)) == {
        "id", "status", "progress", "created_at", "started_at", "finished_at", "metrics", "error", "error_field",
        "campaign_id", "campaign_member", *ITEM_INPUTS,
    }, read


ITEM_INPUTS = ("engine", "material", "knots_per_side", "net_side", "mesh_length", "cable_diameter", "bullet_mass",
               "speed", "shooting_angle", "t_end")
"""The inputs an item of the list shows (``app.api.schemas.Inputs``), each a column."""
