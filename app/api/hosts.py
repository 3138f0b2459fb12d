"""The Host check (an ASGI middleware): a request naming a host outside ``TETHERNET_ALLOWED_HOSTS`` gets a
400 problem document, like every other error of the API (Starlette's TrustedHostMiddleware answers plain
text)."""

from __future__ import annotations

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from app.core.errors import Problem, problem_response


def host_allowed(host: str, allowed: list[str]) -> bool:
    """``host`` (the Host header without its port) against the allowed names: exact, ``*`` for any, or
    ``*.example.org`` for the subdomains of example.org."""
    for pattern in allowed:
        if pattern == "*" or host == pattern or (pattern.startswith("*.") and host.endswith(pattern[1:])):
            return True
    return False


class HostCheck:
    def __init__(self, app: ASGIApp, allowed_hosts: list[str]):
        self.app = app
        self.allowed_hosts = list(allowed_hosts)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket") and "*" not in self.allowed_hosts:
            host = Headers(scope=scope).get("host", "").split(":")[0]
            if not host_allowed(host, self.allowed_hosts):
                problem = Problem(400, "Invalid host", f"this API does not answer to the host {host[:80]!r} "
                                  "(TETHERNET_ALLOWED_HOSTS)", kind="invalid-host")
                await problem_response(problem, scope.get("path"))(scope, receive, send)
                return
        await self.app(scope, receive, send)
