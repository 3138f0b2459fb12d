"""The API's documentation pages render in Chromium with no network beyond the service itself (issue 11):
Swagger UI at /docs lists the operations and ReDoc at /redoc shows them, from the vendored assets; every
request to another host is aborted, and the pages' Content-Security-Policy lets nothing else run."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

from tests.browser.conftest import VIEWPORT, shoot

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(240)]


@pytest.fixture
def offline_page(browser, stack):
    """A page whose every request to a host other than the stack's is aborted (and recorded)."""
    context = browser.new_context(viewport=VIEWPORT, base_url=stack.base_url)
    local = urlsplit(stack.base_url).netloc
    blocked: list[str] = []
    problems: list[str] = []

    def route(route):
        url = urlsplit(route.request.url)
        if url.scheme in ("data", "blob", "about") or url.netloc == local:
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    context.route("**/*", route)
    page = context.new_page()
    page.on("pageerror", lambda error: problems.append(f"script error: {error}"))
    page.on("console", lambda message: message.type == "error" and problems.append(message.text))
    page.set_default_timeout(30_000)
    try:
        yield page, blocked, problems
    finally:
        context.close()


def test_swagger_ui_renders_every_operation_offline(offline_page, stack, artifacts):
    page, blocked, problems = offline_page
    page.goto("/docs")
    page.wait_for_selector(".opblock", timeout=30_000)
    operations = page.locator(".opblock").count()
    assert operations >= 14
    text = page.inner_text("#swagger-ui")
    for summary in ("Submit a scenario", "List simulations", "Submit a campaign", "Database, broker and workers"):
        assert summary in text
    # Open one operation: its problem+json error responses and the baseline example are shown.
    page.locator(".opblock-summary", has_text="Submit a scenario").first.click()
    # The body's frame appears before its sections are drawn (its text was empty in 5 of 14 runs, before and
    # after this session's changes): wait for the responses table, then read it.
    page.wait_for_selector(".opblock-body .responses-wrapper .response")
    body = page.inner_text(".opblock-body")
    assert "application/problem+json" in body or "422" in body
    shoot(page, artifacts, "docs-swagger-ui")
    assert not blocked, f"the page asked for other hosts: {blocked}"
    assert not [p for p in problems if "Content Security Policy" in p or "script error" in p], problems


def test_redoc_renders_offline(offline_page, stack, artifacts):
    page, blocked, problems = offline_page
    page.goto("/redoc")
    page.locator("h2", has_text="Submit a campaign").first.wait_for(timeout=60_000)
    text = page.inner_text("body")
    for summary in ("Submit a scenario", "List simulations", "REQUEST BODY SCHEMA", "422"):
        assert summary in text, summary
    shoot(page, artifacts, "docs-redoc")
    # ReDoc's "Powered by Redocly" footer points at a logo on its CDN: the policy stops it before any request.
    unexpected = [p for p in problems if "script error" in p or ("Content Security Policy" in p and "logo" not in p)]
    assert not unexpected, problems
    assert not blocked, f"the page asked for other hosts: {blocked}"


def test_the_dashboard_links_to_the_local_docs(stack):
    assert 'href="/docs"' in stack.client.get("/dashboard/").text
    for path in ("/docs", "/redoc"):
        page = stack.client.get(path).text
        assert "https://" not in page.replace("https://tethernet.example", ""), path


def test_the_dashboard_pages_run_under_their_policy(offline_page, stack):
    """The dashboard's pages, with their CSP enforced (the other browser tests bypass it to poll): no script
    error and no violation while the runs table, a run's page and the campaigns page load."""
    page, blocked, problems = offline_page
    run = stack.client.post("/v1/simulations", json={"numerics": {"t_end": 0.05}}).json()["id"]
    page.goto("/dashboard/")
    page.locator(f"#runs-table tbody tr[data-id='{run}']").wait_for()
    page.goto(f"/dashboard/simulations/{run}")
    page.locator("#health").wait_for()
    page.wait_for_load_state("networkidle")
    page.goto("/dashboard/campaigns/")
    page.wait_for_load_state("networkidle")
    assert not [p for p in problems if "Content Security Policy" in p or "script error" in p], problems
    assert not blocked
