"""Both engines through the service with its default settings: the ANCF baseline ``{"engine": "ancf"}`` is
accepted (the work limit is in estimated core-seconds, per engine) and runs to ``succeeded``; a run over the
limit is refused naming the field that helps that engine."""

from __future__ import annotations

import pytest

from app.core.config import Settings
from sim import Scenario
from tests.service.stack import start_stack

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(400)]


def test_default_limit_admits_the_ancf_baseline():
    settings = Settings()
    assert Scenario(engine="ancf").core_seconds() < settings.max_run_core_seconds


def test_ancf_baseline_succeeds_through_the_service_with_default_settings(tmp_path):
    def default_lease(stack):  # the service's own lease (30 s), not the test stack's 4 s: an ANCF chunk of
        # progress (50 ms simulated, 1,000 implicit steps) can take longer than 4 s on a loaded machine
        stack.env.pop("TETHERNET_LEASE_SECONDS")
        stack.env.pop("TETHERNET_SWEEP_INTERVAL")

    stack = start_stack(tmp_path, ("w1",), before_api=default_lease)
    try:
        refused = stack.client.post(
            "/v1/simulations", json={"engine": "ancf", "ancf": {"elements_per_cable": 8}, "numerics": {"t_end": 30}}
        )
        assert refused.status_code == 422, refused.text
        assert refused.json()["field"] == "ancf.elements_per_cable"
        assert "segments_per_cable" not in refused.json()["detail"]

        simulation_id = stack.submit({"engine": "ancf"})
        small = stack.submit({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 0}})
        body = stack.wait_status(simulation_id, ("succeeded", "failed"), timeout=300)
        assert body["status"] == "succeeded", body["error"]
        assert body["scenario"]["engine"] == "ancf"
        assert body["metrics"]["peak_found"] is True
        assert body["metrics"]["max_area"] > 80.0  # the paper's baseline opens to ~90 m^2 of 100
        # The quality flags, stored as columns and filterable: ANCF cannot judge its accuracy without verify.
        assert body["metrics"]["converged"] is False
        assert stack.wait_status(small, ("succeeded", "failed"))["metrics"]["converged"] is True
        listed = stack.client.get("/v1/simulations", params={"converged": "false"}).json()
        assert [row["id"] for row in listed["items"]] == [simulation_id]
        listed = stack.client.get("/v1/simulations", params={"converged": "true", "peak_found": "true"}).json()
        assert [row["id"] for row in listed["items"]] == [small]
    finally:
        stack.close()
