"""The request guard (an ASGI middleware): what reaches the routes is a JSON body of bounded size whose
numbers are finite and whose strings a database can store.

- The body's size is counted as it streams in, so a chunked body (no ``Content-Length``) cannot pass the
  limit either: 413 as soon as it does, without reading the rest.
- A body that is not JSON (a form, ``text/plain``) is 415: every operation of the API takes JSON.
- In a JSON body, ``NaN``, ``Infinity`` and numbers beyond the float range (``1e309``), lone UTF-16
  surrogates and NUL characters are 422 naming the field (the dotted path in the body): Python's JSON parser
  accepts them, but a comparison with NaN passes every bound, an infinity breaks the step count, a
  surrogate cannot be encoded in the reply and PostgreSQL refuses NUL in text.
- NUL in the path or a query parameter is 422 too.

Everything else (including malformed JSON) goes to the routes unchanged, the body replayed as read.
"""

from __future__ import annotations

import json
import math
from typing import Any
from urllib.parse import parse_qsl

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.core.errors import Problem, problem_response

BODY_METHODS = ("POST", "PUT", "PATCH", "DELETE")


def _json_media_type(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


def _bad_string(text: str) -> str | None:
    if "\x00" in text:
        return "contains a NUL character"
    if any("\ud800" <= char <= "\udfff" for char in text):
        return "contains a lone UTF-16 surrogate (not a character)"
    return None


def find_unsafe(document: Any) -> tuple[str, str] | None:
    """The first ``(dotted path, reason)`` of a non-finite number or an unstorable string (value or key) in
    a parsed JSON document, or None. Iterative, so that deep nesting cannot exhaust the stack."""
    stack: list[tuple[tuple[str, ...], Any]] = [((), document)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return ".".join(path) or "(body)", "must be a finite number (NaN, Infinity and overflows are refused)"
        if isinstance(value, str):
            reason = _bad_string(value)
            if reason:
                return ".".join(path) or "(body)", reason
        elif isinstance(value, dict):
            for key, item in reversed(list(value.items())):
                reason = _bad_string(key)
                if reason:
                    return ".".join((*path, "(key)")), f"a key {reason}"
                stack.append(((*path, key), item))
        elif isinstance(value, list):
            for index in range(len(value) - 1, -1, -1):
                stack.append(((*path, str(index)), value[index]))
    return None


def invalid(field: str, message: str, kind: str = "value_error") -> Problem:
    return Problem(
        422,
        "Invalid input",
        f"{field}: {message}",
        kind="invalid-input",
        field=field,
        errors=[{"field": field, "message": message, "type": kind}],
    )


class RequestGuard:
    """See the module docstring. ``max_bytes`` is ``TETHERNET_MAX_REQUEST_BYTES``."""

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        problem = self._check_url(scope)
        if problem is None and scope["method"] in BODY_METHODS:
            problem, receive = await self._check_body(scope, receive)
        if problem is not None:
            await problem_response(problem, scope.get("path"))(scope, receive, send)
            return
        await self.app(scope, receive, send)

    @staticmethod
    def _check_url(scope: Scope) -> Problem | None:
        if "\x00" in scope.get("path", ""):
            return invalid("(path)", "the path contains a NUL character")
        query = scope.get("query_string", b"").decode("latin-1")
        for name, value in parse_qsl(query, keep_blank_values=True):
            if "\x00" in name or "\x00" in value:
                return invalid(name.replace("\x00", "") or "(query)", "contains a NUL character")
        return None

    def _too_large(self, size: str) -> Problem:
        return Problem(
            413,
            "Request too large",
            f"the body has {size} bytes; allowed: at most {self.max_bytes} (TETHERNET_MAX_REQUEST_BYTES)",
            kind="too-large",
        )

    async def _check_body(self, scope: Scope, receive: Receive) -> tuple[Problem | None, Receive]:
        headers = {key.decode("latin-1").lower(): value.decode("latin-1") for key, value in scope["headers"]}
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > self.max_bytes:
            return self._too_large(length), receive
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return None, _replay([message], receive)
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                return self._too_large(f"more than {self.max_bytes}"), receive
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replay = _replay([{"type": "http.request", "body": body, "more_body": False}], receive)
        if not body:
            return None, replay
        # A body without a type is refused as one of another type: FastAPI would read it as bytes, not JSON, and
        # answer that a valid JSON object "should be a valid dictionary".
        content_type = headers.get("content-type", "")
        if not _json_media_type(content_type):
            media = content_type.split(";", 1)[0].strip()[:100]
            problem = Problem(
                415,
                "Unsupported media type",
                f"the body is {media or 'of no type'}; allowed: application/json (send it with "
                "'Content-Type: application/json', e.g. curl --json @file.json)",
                kind="unsupported-media-type",
            )
            return problem, replay
        return self._check_json(body), replay

    @staticmethod
    def _check_json(body: bytes) -> Problem | None:
        try:
            document = json.loads(body)
        except json.JSONDecodeError:
            return None  # the route answers a JSON syntax error with its position
        except RecursionError:
            return invalid("(body)", "the JSON is nested too deeply", "json_invalid")
        except ValueError as error:  # e.g. an integer of more than 4300 digits, or bytes that are not UTF-8
            return invalid("(body)", f"the body cannot be read as JSON ({str(error)[:120]})", "json_invalid")
        unsafe = find_unsafe(document)
        if unsafe is not None:
            return invalid(*unsafe)
        return None


def _replay(messages: list[Message], then: Receive) -> Receive:
    """``messages`` first, then the connection's own ``receive`` (which reports the client leaving)."""
    pending = list(messages)

    async def receive() -> Message:
        if pending:
            return pending.pop(0)
        return await then()

    return receive
