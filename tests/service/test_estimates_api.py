"""``/v1/estimates``: the work of a scenario and of a campaign, as the service itself counts it before a
submission (members as the design expands them, ``for_each`` included; the engines' estimates; the limit
problems submitting it would answer), and nothing stored or queued."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from sim import Scenario
from sim.campaign import load_spec
from tests.service.conftest import migrated_settings

MONTE_CARLO_OVER_MATERIALS = {
    "name": "mc over materials",
    "base": {"net": {"knots_per_side": 5}, "numerics": {"t_end": 0.5, "snapshot_count": 0}},
    "design": {
        "kind": "monte_carlo", "samples": 10, "seed": 3,
        "for_each": {"net.material": ["spectra", "kevlar", "zylon", "carbon_fibre"]},
        "distributions": {"bullets.speed": {"uniform": {"low": 10, "high": 20}}},
    },
}


@pytest.fixture
def client(tmp_path):
    settings = migrated_settings(tmp_path, max_campaign_members=100)
    with TestClient(create_app(settings)) as client:
        yield client


def test_a_scenario_estimate_is_the_engine_s(client):
    body = client.post("/v1/estimates/simulation", json={}).json()
    work = Scenario().work()
    assert body["members"] == 1 and body["within_limits"] and body["problems"] == []
    assert body["node_steps"] == work.node_steps and body["core_seconds"] == work.core_seconds
    assert body["engines"] == {"mass_spring": 1} and body["time_step"] == work.time_step
    # Beyond this service's work limits: the problem the submission would answer, with its field.
    heavy = {"net": {"knots_per_side": 21, "segments_per_cable": 4}, "numerics": {"t_end": 30.0}}  # ~600 core-s
    beyond = client.post("/v1/estimates/simulation", json=heavy).json()
    assert not beyond["within_limits"] and beyond["problems"][0]["field"] == "net.knots_per_side", beyond
    assert beyond["core_seconds"] > beyond["limits"]["max_run_core_seconds"]
    # An input above the bound this service narrows it to, which the OpenAPI document gives as its maximum, is an
    # invalid request (found by the fuzzer: 201 snapshots answered 200 against the document's maximum of 200).
    for body, field in (({"numerics": {"t_end": 60.0}}, "numerics.t_end"),
                        ({"numerics": {"snapshot_count": 201}}, "numerics.snapshot_count")):
        refused = client.post("/v1/estimates/simulation", json=body)
        assert refused.status_code == 422 and refused.json()["field"] == field, refused.text
        assert refused.json()["detail"] == client.post("/v1/simulations", json=body).json()["detail"]
    campaign = {"name": "x", "base": {"numerics": {"t_end": 60.0}},
                "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 12]}}}
    refused = client.post("/v1/estimates/campaign", json=campaign)
    assert refused.status_code == 422 and refused.json()["field"] == "base.numerics.t_end", refused.text
    invalid = client.post("/v1/estimates/simulation", json={"bullets": {"mass": -1}})
    assert invalid.status_code == 422 and invalid.json()["field"] == "bullets.mass"
    assert client.get("/v1/simulations").json()["total"] == 0


def test_a_campaign_estimate_counts_for_each_and_sums_the_members(client):
    body = client.post("/v1/estimates/campaign", json=MONTE_CARLO_OVER_MATERIALS).json()
    members = load_spec(MONTE_CARLO_OVER_MATERIALS).expand()
    assert body["members"] == len(members) == 40  # 10 samples for each of 4 materials
    assert body["within_limits"] and body["engines"] == {"mass_spring": 40}
    assert body["node_steps"] == pytest.approx(sum(m.scenario.work().node_steps for m in members), rel=1e-12)
    assert body["core_seconds"] == pytest.approx(sum(m.scenario.work().core_seconds for m in members), rel=1e-12)

    too_many = {**MONTE_CARLO_OVER_MATERIALS, "design": {**MONTE_CARLO_OVER_MATERIALS["design"], "samples": 30}}
    over = client.post("/v1/estimates/campaign", json=too_many).json()
    assert over["members"] == 120 and not over["within_limits"] and over["node_steps"] is None
    assert over["problems"][0]["field"] == "design" and "above the limit of 100" in over["problems"][0]["message"]

    bad = {**MONTE_CARLO_OVER_MATERIALS, "design": {"kind": "grid", "parameters": {"bullets.sped": [1, 2]}}}
    problem = client.post("/v1/estimates/campaign", json=bad).json()
    assert problem["field"] == "design.parameters" and "bullets.sped" in problem["detail"]
    assert client.get("/v1/campaigns").json()["total"] == 0


def test_a_capture_scenario_estimate_counts_the_contact_step(client):
    from tests.test_capture_work import SMALL_CAPTURE

    work = Scenario.model_validate(SMALL_CAPTURE).work()
    body = client.post("/v1/estimates/simulation", json=SMALL_CAPTURE).json()
    assert body["node_steps"] == work.node_steps and body["contact_time_step"] == work.contact_time_step
    deployment_only = Scenario.model_validate({k: v for k, v in SMALL_CAPTURE.items() if k != "target"}).work()
    assert body["node_steps"] > deployment_only.node_steps and deployment_only.contact_time_step is None
