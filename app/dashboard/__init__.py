"""The web dashboard: HTML pages and static files served by the API itself.

The pages read everything through the public ``/v1`` API (``fetch`` from the browser), so any other
dashboard can show the same. The only thing the server puts into a page is the paper baseline scenario
(``sim.Scenario()`` as JSON) that pre-fills the submission form. Libraries are vendored under
``app/static/vendor`` (see its README); no CDN and no build step at run time.

``install(app)`` adds ``/`` (redirect), ``/dashboard/...`` (pages) and ``/dashboard/static/...`` (files).
"""

from app.dashboard.router import STATIC_DIR, install, router

__all__ = ["STATIC_DIR", "install", "router"]
