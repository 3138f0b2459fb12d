"""The dashboard's work estimates are the server's (``/v1/estimates``), not re-derived in JavaScript: a Monte
Carlo campaign over four materials (``for_each``) shows the 40 members the service makes, with the
service's work and core-seconds; the simulation form shows the engine's estimate of the scenario, for the
ANCF engine too."""

from __future__ import annotations

import json

import pytest

from tests.browser.conftest import shoot

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(300)]

MONTE_CARLO_OVER_MATERIALS = {
    "name": "mc over materials",
    "base": {"numerics": {"snapshot_count": 0}},
    "design": {
        "kind": "monte_carlo", "samples": 10, "seed": 3,
        "for_each": {"net.material": ["spectra", "kevlar", "zylon", "carbon_fibre"]},
        "distributions": {"bullets.speed": {"uniform": {"low": 10, "high": 20}}},
    },
}


def shown(page, selector: str) -> dict:
    page.wait_for_selector(f"{selector}[data-members]:not([data-pending])")
    return page.eval_on_selector(selector, "e => ({...e.dataset, text: e.textContent})")


def test_campaign_estimate_is_the_server_s_with_for_each(page, stack, artifacts):
    page.goto("/dashboard/campaigns/")
    shown(page, "#campaign-size")  # the example loaded with the page
    page.fill("#campaign-json", json.dumps(MONTE_CARLO_OVER_MATERIALS))
    page.wait_for_function("document.querySelector('#campaign-size').dataset.members === '40'")
    on_page = shown(page, "#campaign-size")
    server = stack.client.post("/v1/estimates/campaign", json=MONTE_CARLO_OVER_MATERIALS).json()
    assert server["members"] == 40  # 10 samples x 4 materials
    assert int(on_page["members"]) == server["members"]
    assert float(on_page["nodeSteps"]) == server["node_steps"]
    assert float(on_page["coreSeconds"]) == server["core_seconds"]
    assert on_page["withinLimits"] == "true" and on_page["text"].startswith("40 members")
    shoot(page, artifacts, "12-campaign-estimate")


def test_simulation_form_shows_the_engine_s_estimate(page, stack):
    page.goto("/dashboard/")
    baseline = shown(page, "#work-estimate")
    scenario = json.loads(page.input_value("#scenario-json"))
    server = stack.client.post("/v1/estimates/simulation", json=scenario).json()
    assert float(baseline["coreSeconds"]) == server["core_seconds"] and baseline["members"] == "1"
    page.select_option("select[data-path='engine']", "ancf")
    page.wait_for_function("document.querySelector('#work-estimate').textContent !== " + json.dumps(baseline["text"]))
    ancf = shown(page, "#work-estimate")
    scenario = json.loads(page.input_value("#scenario-json"))
    assert scenario["engine"] == "ancf"
    server = stack.client.post("/v1/estimates/simulation", json=scenario).json()
    assert float(ancf["coreSeconds"]) == server["core_seconds"] and ancf["withinLimits"] == "true"
