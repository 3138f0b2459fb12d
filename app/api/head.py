"""``HEAD`` of every ``GET`` route (RFC 9110: a general-purpose server answers HEAD wherever it answers GET): the
GET's status and headers, without its body. FastAPI's routes answer only the methods they declare, so a HEAD of
``/v1/health`` (a load balancer's probe) was a 405."""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class HeadAsGet:
    """Run a HEAD request as its GET and send only the response's start (status and headers, Content-Length
    included)."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return

        async def without_body(message: Message) -> None:
            if message["type"] == "http.response.body":
                if not message.get("more_body", False):
                    await send({"type": "http.response.body", "body": b"", "more_body": False})
                return
            await send(message)

        await self.app({**scope, "method": "GET"}, receive, without_body)
