"""Routes of the dashboard's pages (HTML) and the mount of its static files."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException

from sim import Scenario

PAGES_DIR = Path(__file__).resolve().parent / "pages"
STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
STATIC_URL = "/dashboard/static"

router = APIRouter(include_in_schema=False)

ASSET_SUFFIXES = frozenset({".css", ".js", ".mjs", ".map", ".png", ".svg", ".ico", ".woff", ".woff2"})
"""What ``/dashboard/static`` serves: the pages' assets. Anything else in the package directory (its
``__init__.py``, ``__pycache__``, READMEs and licence notes) answers 404."""


class AssetFiles(StaticFiles):
    """Static files restricted to :data:`ASSET_SUFFIXES`, outside any dot or ``__pycache__`` directory."""

    def get_path(self, scope) -> str:
        path = super().get_path(scope)
        parts = Path(path).parts
        if Path(path).suffix.lower() not in ASSET_SUFFIXES or any(
            part.startswith((".", "__")) for part in parts
        ):
            raise HTTPException(status_code=404)
        return path


@lru_cache
def baseline_json() -> str:
    """The paper baseline (``sim.Scenario()``), safe to embed in a ``<script type="application/json">``."""
    text = json.dumps(Scenario().model_dump(mode="json"), indent=2)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


@lru_cache(maxsize=16)
def _template(name: str) -> str:
    return (PAGES_DIR / name).read_text(encoding="utf-8")


def _page(name: str, title: str) -> HTMLResponse:
    body = _template(name)
    layout = _template("layout.html")
    html = (
        layout.replace("{{BODY}}", body)
        .replace("{{TITLE}}", title)
        .replace("{{STATIC}}", STATIC_URL)
        .replace("{{BASELINE}}", baseline_json())
    )
    return HTMLResponse(html, headers={"Cache-Control": "no-cache"})


@router.api_route("/", methods=["GET", "HEAD"])
def root() -> RedirectResponse:
    return RedirectResponse("/dashboard/", status_code=307)


@router.api_route("/dashboard", methods=["GET", "HEAD"])
def dashboard_root() -> RedirectResponse:
    return RedirectResponse("/dashboard/", status_code=307)


@router.get("/dashboard/", response_class=HTMLResponse)
def simulations_page() -> HTMLResponse:
    return _page("simulations.html", "Simulations")


@router.get("/dashboard/simulations/{simulation_id}", response_class=HTMLResponse)
def simulation_page(simulation_id: str) -> HTMLResponse:
    return _page("simulation.html", "Simulation")


@router.get("/dashboard/campaigns/", response_class=HTMLResponse)
def campaigns_page() -> HTMLResponse:
    return _page("campaigns.html", "Campaigns")


@router.get("/dashboard/campaigns")
def campaigns_root() -> RedirectResponse:
    return RedirectResponse("/dashboard/campaigns/", status_code=307)


@router.get("/dashboard/campaigns/{campaign_id}", response_class=HTMLResponse)
def campaign_page(campaign_id: str) -> HTMLResponse:
    return _page("campaign.html", "Campaign")


def install(app: FastAPI) -> None:
    """Add the dashboard to the service's application (called by ``app.api.main.create_app``)."""
    app.mount(STATIC_URL, AssetFiles(directory=STATIC_DIR), name="dashboard-static")
    app.include_router(router)
