"""Fixtures of the browser tests: the real service (API + one worker on embedded SQLite, started by the
service tests' ``tests.service.stack``), Debian's Chromium driven by Playwright, and screenshots.

Chromium is never downloaded: the tests use ``/usr/bin/chromium`` (``TETHERNET_CHROMIUM`` overrides) and
fail, not skip, when it is missing, naming the command that installs it (``.ci/run`` runs it).
Screenshots go to ``artifacts/browser/`` at the repository root (gitignored).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.service.stack import ROOT, start_stack

CHROMIUM = os.environ.get("TETHERNET_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = ROOT / "artifacts" / "browser"
VIEWPORT = {"width": 1400, "height": 900}


def _chromium_executable() -> str:
    path = shutil.which(CHROMIUM) or (CHROMIUM if os.access(CHROMIUM, os.X_OK) else None)
    if path is None:
        pytest.fail(
            f"Chromium not found at {CHROMIUM}: the browser tests need Debian's chromium "
            "(apt-get update && apt-get install -y chromium; .ci/run does this) or TETHERNET_CHROMIUM "
            "pointing at a Chromium binary. They never download a browser.",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def browser():
    executable = _chromium_executable()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as error:  # pragma: no cover - dev extras missing
        pytest.fail(f"playwright (python) is not installed: {error}; pip install -e '.[dev]'", pytrace=False)
    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        try:
            yield instance
        finally:
            instance.close()


SOFT_TIME_LIMIT = 30.0
"""TETHERNET_TASK_SOFT_TIME_LIMIT of the worker [s]: far above the runs the pages show (seconds each), so that
an over-long run can be the failed run (``test_dashboard.test_failed_run_shows_its_reason``)."""


@pytest.fixture(scope="session")
def stack(tmp_path_factory):
    """The API (``tethernet serve``) and one real worker process (``tethernet worker``) on SQLite and the
    SQLAlchemy broker in a temporary data directory; stopped at the end whatever happens."""
    running = start_stack(
        tmp_path_factory.mktemp("dashboard"), ("w1",),
        before_api=lambda stack: stack.env.update(TETHERNET_TASK_SOFT_TIME_LIMIT=str(SOFT_TIME_LIMIT)),
    )
    try:
        yield running
    finally:
        running.close()


class PageErrors(list):
    """Uncaught exceptions of a page's scripts; a test fails if any is left."""


@pytest.fixture
def page(browser, stack):
    """A fresh browser page on the stack's origin; fails the test on an uncaught script error, and checks
    that the page fetched nothing from any other origin (everything is served by the API)."""
    # Playwright's wait_for_function evaluates its predicate as a string, which the pages' policy (no eval)
    # refuses; tests/browser/test_docs.py checks the pages under their real Content-Security-Policy.
    context = browser.new_context(
        viewport=VIEWPORT, base_url=stack.base_url, accept_downloads=True, bypass_csp=True
    )
    tab = context.new_page()
    errors = PageErrors()
    foreign: list[str] = []
    tab.on("pageerror", lambda error: errors.append(str(error)))
    tab.on("console", lambda message: message.type == "error" and print(f"console error: {message.text}"))

    def _request(request):
        url = request.url
        if not (url.startswith(stack.base_url) or url.startswith(("data:", "blob:", "about:"))):
            foreign.append(url)

    tab.on("request", _request)
    tab.set_default_timeout(30_000)
    try:
        yield tab
    finally:
        context.close()
    assert not errors, f"uncaught script errors: {errors}"
    assert not foreign, f"requests to other origins (no CDN allowed): {foreign}"


def shoot(page, artifacts: Path, name: str, full_page: bool = True) -> Path:
    path = artifacts / f"{name}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path
