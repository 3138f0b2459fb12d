"""The dashboard with access control on: without a key the runs table says a key is needed; a key typed
into the top bar is kept in localStorage and sent with every call (downloads included), and shows that
team's runs only."""

from __future__ import annotations

import pytest

from tests.browser.conftest import shoot
from tests.service.stack import Stack, start_stack
from tethernet_client import Client

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(240)]

SHORT = {"numerics": {"t_end": 0.3, "stop_after_first_expansion": False, "snapshot_count": 2}}


def make_keys(stack: Stack) -> None:
    stack.keys = {team: stack.cli("keys", "create", "--team", team).stdout.strip() for team in ("red", "blue")}


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """A stack of its own (the other browser tests run open), with keys of two teams."""
    running = start_stack(tmp_path_factory.mktemp("dashboard-keys"), ("w1",), before_api=make_keys)
    yield running
    running.close()


def test_the_key_field_sends_the_key_and_scopes_the_runs(page, stack, artifacts):
    with Client(stack.base_url, api_key=stack.keys["red"]) as tn:
        run = tn.wait(tn.submit(SHORT).id, timeout=120)
    assert run.status == "succeeded"

    page.goto("/dashboard/")
    page.wait_for_selector("#runs-table tbody td.empty:has-text('API key is required')")
    page.wait_for_selector("#api-key.needed")  # the field to fill is pointed at
    page.fill("#api-key", stack.keys["red"])
    with page.expect_navigation():
        page.dispatch_event("#api-key", "change")
    page.wait_for_selector(f"#runs-table tbody tr[data-id='{run.id}']")
    assert page.evaluate("localStorage.getItem('tethernet.apiKey')") == stack.keys["red"]
    shoot(page, artifacts, "20-dashboard-with-key", full_page=False)

    # The run page and its CSV download, fetched with the key.
    page.goto(f"/dashboard/simulations/{run.id}")
    page.wait_for_selector("body[data-ready='true']", timeout=30_000)
    with page.expect_download() as download:
        page.click("#download-csv")
    with open(download.value.path()) as handle:
        assert handle.readline().startswith("time,")

    # Another team's key: the run is not listed.
    page.evaluate(f"localStorage.setItem('tethernet.apiKey', {stack.keys['blue']!r})")
    page.goto("/dashboard/")
    page.wait_for_selector("#runs-table tbody td.empty:has-text('no simulation matches')")
    assert page.locator(f"#runs-table tbody tr[data-id='{run.id}']").count() == 0
