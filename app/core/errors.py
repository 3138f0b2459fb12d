"""Errors as problem+json (RFC 9457): ``type``, ``title``, ``status``, ``detail``, and for invalid input
``field`` (dotted path of the first offending input, as in the scenario) and ``errors`` (all of them)."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from sim.errors import validation_message
from sim.field_range import range_of, told_with_range

PROBLEM_JSON = "application/problem+json"
PROBLEM_BASE = "https://tethernet.example/problems/"


class Problem(Exception):
    """Raise from a route to answer with a problem document."""

    def __init__(
        self,
        status: int,
        title: str,
        detail: str,
        kind: str = "about:blank",
        field: str | None = None,
        errors: list[dict[str, Any]] | None = None,
        headers: dict[str, str] | None = None,
    ):
        super().__init__(detail)
        self.status = status
        self.title = title
        self.detail = detail
        self.kind = kind
        self.field = field
        self.errors = errors
        self.headers = headers


ECHO_CHARS = 80
"""Longest excerpt of an offending input echoed in ``errors[].input`` [characters]."""
MESSAGE_CHARS = 400
"""Longest message or detail in a problem document [characters]."""
MAX_ERRORS = 20
"""Most entries of ``errors`` in one problem document (the detail counts the rest)."""


def _short(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, lone surrogates and NUL replaced, so that it encodes as UTF-8."""
    if len(text) > limit:
        text = text[: limit - 1] + "\u2026"
    return text.encode("utf-8", "replace").decode("utf-8").replace("\x00", "\ufffd")


def encodable(value: Any, limit: int = MESSAGE_CHARS) -> Any:
    """A copy of a problem body that JSON can encode: short strings, non-finite numbers as strings."""
    if isinstance(value, str):
        return _short(value, limit)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {_short(str(key), 100): encodable(item, limit) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [encodable(item, limit) for item in value]
    if value is None or isinstance(value, bool | int | float):
        return value
    return _short(str(value), limit)


def echo(value: Any) -> Any:
    """An excerpt of an offending input for ``errors[].input``: scalars as they are (long ones cut), bytes
    decoded, containers left out (the field names where in them)."""
    if isinstance(value, bytes | bytearray):
        value = bytes(value[: ECHO_CHARS * 4]).decode("utf-8", "replace")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        value = str(value)
    if isinstance(value, str):
        return _short(value, ECHO_CHARS)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, bool | int | float):
        return value
    return None


def problem_response(problem: Problem, instance: str | None = None) -> JSONResponse:
    body: dict[str, Any] = {
        "type": problem.kind if problem.kind == "about:blank" else PROBLEM_BASE + problem.kind,
        "title": problem.title,
        "status": problem.status,
        "detail": problem.detail,
    }
    if instance:
        body["instance"] = instance
    if problem.field is not None:
        body["field"] = problem.field
    if problem.errors is not None:
        body["errors"] = problem.errors[:MAX_ERRORS]
    return JSONResponse(
        encodable(body), status_code=problem.status, media_type=PROBLEM_JSON, headers=problem.headers
    )


def field_path(loc: tuple | list) -> str:
    """``("body", "net", "knots_per_side")`` -> ``net.knots_per_side``; query parameters keep their name."""
    parts = [str(part) for part in loc]
    if parts and parts[0] in ("body", "query", "path", "header"):
        parts = parts[1:]
        if loc[0] == "body" and len(loc) == 2 and isinstance(loc[1], int):
            parts = []  # position of a JSON syntax error, not a field
    return ".".join(parts) or "(body)"


WORK_LIMIT = "work_limit"
"""The ``type`` of an error item beyond a work limit, the service's or the library's (problem kind work-limit)."""


def validation_problem(
    errors: list[dict[str, Any]], explain: Callable[[list[dict]], list[dict]] | None = None
) -> Problem:
    """A 422 problem from pydantic's errors; ``explain`` may reword the items (the service's limits)."""
    items = []
    for error in errors:
        field = field_path(error.get("loc", ()))
        message = validation_message(error) if "msg" in error else "invalid"
        item = {"field": field, "message": message, "type": error.get("type")}
        if "input" in error and echo(error["input"]) is not None:
            item["input"] = echo(error["input"])
        items.append(item)
    if explain is not None:
        items = explain(items)
    first = items[0] if items else {"field": "(body)", "message": "invalid request"}
    detail = f"{first['field']}: {first['message']}"
    if len(items) > 1:
        detail += f" (and {len(items) - 1} more)"
    if first.get("type") == WORK_LIMIT:  # told by ``explain`` (the library's limits told as the service's)
        return Problem(422, "Beyond the work limits", detail, kind="work-limit", field=first["field"], errors=items)
    return Problem(422, "Invalid input", detail, kind="invalid-input", field=first["field"], errors=items)


def with_parameter_ranges(request: Request, errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``errors`` with each crossed bound of a query, path or header parameter followed by the parameter's whole
    range ("offset: Input should be greater than or equal to 0; allowed: 0 to 1000000000"), as a body's field is
    told (:func:`sim.field_range.told_with_range`): pydantic names only the bound crossed."""
    dependant = getattr(request.scope.get("route"), "dependant", None)
    if dependant is None:
        return errors
    parameters = {(where, parameter.alias): parameter.field_info
                  for where, listed in (("query", dependant.query_params), ("path", dependant.path_params),
                                        ("header", dependant.header_params))
                  for parameter in listed}
    completed = []
    for error in errors:
        field = parameters.get(tuple(error.get("loc", ()))[:2])
        if field is not None:
            error = {**error, "msg": told_with_range(error, lambda field=field: range_of(field))}
        completed.append(error)
    return completed


def install(app: FastAPI, explain: Callable[[list[dict]], list[dict]] | None = None) -> None:
    """The handlers answering problem+json; ``explain`` rewords validation errors (see validation_problem)."""

    @app.exception_handler(Problem)
    async def _problem(request: Request, problem: Problem):
        return problem_response(problem, request.url.path)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, error: RequestValidationError):
        errors = with_parameter_ranges(request, list(error.errors()))
        return problem_response(validation_problem(errors, explain), request.url.path)

    @app.exception_handler(OperationalError)
    async def _database_down(request: Request, error: OperationalError):
        logging.getLogger("app").error("database unreachable on %s %s: %s", request.method, request.url.path, error)
        problem = Problem(
            503,
            "Database unreachable",
            "the results database cannot be reached; try again later",
            kind="database-unreachable",
        )
        return problem_response(problem, request.url.path)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, error: Exception):
        logging.getLogger("app").exception("unhandled error on %s %s", request.method, request.url.path)
        problem = Problem(500, "Internal error", f"the server failed on this request ({type(error).__name__})")
        return problem_response(problem, request.url.path)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, error: StarletteHTTPException):
        title = {404: "Not found", 405: "Method not allowed", 413: "Request too large"}.get(error.status_code, "Error")
        headers = dict(getattr(error, "headers", None) or {})
        if error.status_code == 405:
            headers["Allow"] = ", ".join(allowed_methods(request))
        problem = Problem(error.status_code, title, str(error.detail)[:MESSAGE_CHARS], headers=headers or None)
        return problem_response(problem, request.url.path)


HTTP_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def allowed_methods(request: Request) -> list[str]:
    """Every method some route answers at the request's path (Starlette's 405 names only the first route's):
    each method asked of the app's routes, which fully match a path and method. Reading the routes' ``methods``
    instead found none once FastAPI wrapped included routers (0.168), and every 405 said ``Allow:`` empty."""
    allowed = [method for method in HTTP_METHODS
               if any(route.matches({**request.scope, "method": method})[0] == Match.FULL
                      for route in request.app.router.routes)]
    # A GET route answers HEAD as well (app.api.head), which the routes themselves do not declare.
    return [method for method in HTTP_METHODS if method in allowed or (method == "HEAD" and "GET" in allowed)]
