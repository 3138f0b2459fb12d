"""The API's documentation pages, ``/docs`` (Swagger UI) and ``/redoc`` (ReDoc), rendered from assets
vendored in the package (``app/static/vendor``, see its README), so that they work without internet.

FastAPI's page builders inline a small start-up script; each page's Content-Security-Policy allows that
script by its SHA-256 hash and nothing else inline."""

from __future__ import annotations

import base64
import hashlib
import re

from fastapi import APIRouter
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse

from app.dashboard.router import STATIC_URL

VENDOR = f"{STATIC_URL}/vendor"
OPENAPI_URL = "/openapi.json"
TITLE = "tethernet API"

router = APIRouter(include_in_schema=False)

_INLINE_SCRIPT = re.compile(r"<script>(.*?)</script>", re.DOTALL)


def _with_policy(page: HTMLResponse, workers: bool = False) -> HTMLResponse:
    """``page`` with a CSP allowing its own inline scripts (by hash), the vendored assets and the API."""
    hashes = " ".join(
        "'sha256-" + base64.b64encode(hashlib.sha256(script.encode()).digest()).decode() + "'"
        for script in _INLINE_SCRIPT.findall(page.body.decode())
    )
    policy = (
        f"default-src 'self'; script-src 'self' {hashes}; style-src 'self' 'unsafe-inline'; "
        "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; object-src 'none'; "
        "base-uri 'self'; form-action 'self'; frame-ancestors 'none'"
    )
    if workers:
        policy += "; worker-src 'self' blob:"
    page.headers["content-security-policy"] = policy
    return page


@router.get("/docs", response_class=HTMLResponse)
def swagger_ui() -> HTMLResponse:
    page = get_swagger_ui_html(
        openapi_url=OPENAPI_URL,
        title=f"{TITLE} - Swagger UI",
        swagger_js_url=f"{VENDOR}/swagger-ui/swagger-ui-bundle.js",
        swagger_css_url=f"{VENDOR}/swagger-ui/swagger-ui.css",
        swagger_favicon_url="data:,",
    )
    return _with_policy(page)


@router.get("/redoc", response_class=HTMLResponse)
def redoc() -> HTMLResponse:
    page = get_redoc_html(
        openapi_url=OPENAPI_URL,
        title=f"{TITLE} - ReDoc",
        redoc_js_url=f"{VENDOR}/redoc/redoc.standalone.js",
        redoc_favicon_url="data:,",
        with_google_fonts=False,
    )
    return _with_policy(page, workers=True)
