"""The OpenAPI document as a contract a client generator can use.

FastAPI's document is completed here, once, when first asked for:
- every error response is ``application/problem+json`` with the :class:`~app.api.schemas.ProblemDocument`
  schema (FastAPI's own ``HTTPValidationError`` is not what the service answers), and every operation lists
  the errors it can answer: 422 and 503 always, 404 with a path parameter, 413 and 415 with a body;
- the request bodies carry the examples of ``examples/`` (when the source tree is there);
- the scenario inputs whose bound the service narrows (``app.services.limits.NARROWED``) show the service's
  bound, the one a request is held to.

Operation ids are ``<resource>-<action>`` (``simulations-create``): set on each route, and made the same
way for a route that sets none (:func:`operation_id`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute

from app.api.schemas import ProblemDocument
from app.core.config import Settings
from app.core.errors import PROBLEM_JSON
from app.services.limits import NARROWED

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"

ERRORS = {
    404: "Not found (problem+json)",
    413: "Request body too large (problem+json)",
    415: "The body is not JSON (problem+json)",
    422: "Invalid input, naming the field (problem+json)",
    503: "The database cannot be reached (problem+json)",
}

EXAMPLES = {
    "simulations-create": ("paper-baseline.json", "The paper's baseline (Shan, Guo & Gill 2017, Table 2)"),
    "campaigns-create": ("paper-study.json", "The paper's univariate study: 88 members"),
}


LINKS = {
    "simulations-create": ("simulation_id", ("simulations-get", "simulations-cancel", "simulations-timeseries",
                                             "simulations-snapshots")),
    "campaigns-create": ("campaign_id", ("campaigns-get", "campaigns-cancel", "campaigns-results",
                                         "campaigns-sensitivity")),
}
"""OpenAPI links from a submission's ``id`` to the operations on what it made (clients and the fuzzer
follow them)."""


def operation_id(route: APIRoute) -> str:
    """``<first tag>-<function name with dashes>`` for a route that sets no ``operation_id``."""
    resource = str(route.tags[0]) if route.tags else "service"
    return f"{resource}-{route.name.replace('_', '-')}"


def _component(openapi: dict[str, Any], model: type) -> dict[str, str]:
    """Add a pydantic model (and the models it nests) to the document's schemas; returns its reference."""
    schemas = openapi.setdefault("components", {}).setdefault("schemas", {})
    definition = model.model_json_schema(ref_template="#/components/schemas/{model}")
    for name, nested in definition.pop("$defs", {}).items():
        schemas.setdefault(name, nested)
    schemas[model.__name__] = definition
    return {"$ref": f"#/components/schemas/{model.__name__}"}


def _problem_schema(openapi: dict[str, Any]) -> dict[str, str]:
    reference = _component(openapi, ProblemDocument)
    for unused in ("HTTPValidationError", "ValidationError"):
        openapi["components"]["schemas"].pop(unused, None)
    return reference


def _declares_own_schema(response: dict[str, Any]) -> bool:
    for media in response.get("content", {}).values():
        reference = media.get("schema", {}).get("$ref", "")
        if reference and not reference.endswith("/HTTPValidationError"):
            return True
    return False


def _errors(openapi: dict[str, Any]) -> None:
    problem = _problem_schema(openapi)
    for item in openapi.get("paths", {}).values():
        for operation in item.values():
            statuses = {422, 503}
            if any(p.get("in") == "path" for p in operation.get("parameters", [])):
                statuses.add(404)
            if "requestBody" in operation:
                statuses |= {413, 415}
            responses = operation.setdefault("responses", {})
            for status in statuses:
                responses.setdefault(str(status), {"description": ERRORS[status]})
            for status, response in responses.items():
                if int(status) >= 400 and not _declares_own_schema(response):
                    response["content"] = {PROBLEM_JSON: {"schema": problem}}


def _examples(openapi: dict[str, Any]) -> None:
    for item in openapi.get("paths", {}).values():
        for operation in item.values():
            example = EXAMPLES.get(operation.get("operationId"))
            path = EXAMPLES_DIR / example[0] if example else None
            if path is None or not path.is_file():
                continue
            media = operation["requestBody"]["content"]["application/json"]
            media["examples"] = {path.stem: {"summary": example[1], "value": json.loads(path.read_text())}}


def _links(openapi: dict[str, Any]) -> None:
    for item in openapi.get("paths", {}).values():
        for operation in item.values():
            link = LINKS.get(operation.get("operationId"))
            if link is None:
                continue
            parameter, targets = link
            response = operation["responses"]["202"]
            response["links"] = {
                target.split("-", 1)[1]: {"operationId": target, "parameters": {parameter: "$response.body#/id"}}
                for target in targets
            }


SAMPLE_LIMITS = ("simulations-timeseries",)
"""Operations whose ``limit`` counts samples of one series (default all), not rows of a page: no page size."""


def _service_bounds(openapi: dict[str, Any], settings: Settings) -> None:
    """``maximum`` of each narrowed scenario input and of every page size is this service's
    (``TETHERNET_MAX_*``)."""
    for item in openapi.get("paths", {}).values():
        for operation in item.values():
            if operation.get("operationId") in SAMPLE_LIMITS:
                continue
            for parameter in operation.get("parameters", []):
                if parameter.get("name") == "limit" and parameter.get("in") == "query":
                    schema = parameter["schema"]
                    for variant in schema.get("anyOf", [schema]):
                        if variant.get("type") == "integer":
                            variant["maximum"] = settings.max_page_size
    schemas = openapi.get("components", {}).get("schemas", {})
    sections = {"net": "NetConfig", "numerics": "NumericsConfig"}
    for path, (setting, _low, _unit) in NARROWED.items():
        section, name = path.split(".")
        for component in (sections[section], f"{sections[section]}-Input"):
            field = schemas.get(component, {}).get("properties", {}).get(name)
            if field is not None:
                field["maximum"] = getattr(settings, setting)
                field["description"] = f"{field.get('description', '')} (this service: at most {field['maximum']})"


def _metrics(openapi: dict[str, Any]) -> None:
    """Type ``metrics`` by the library's :class:`sim.result.Metrics` (the response models stay pydantic-only
    for the client, so they carry it as an object)."""
    from sim.result import Metrics

    reference = _component(openapi, Metrics)
    schemas = openapi["components"]["schemas"]
    for name in ("SimulationSummary", "SimulationDetail"):
        field = schemas.get(name, {}).get("properties", {}).get("metrics")
        if field is not None:
            description = field.get("description")
            field.clear()
            field.update({"anyOf": [reference, {"type": "null"}],
                          "description": description})


def install(app: FastAPI, settings: Settings) -> None:
    """Replace ``app.openapi`` by the completed document (built once)."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            document = get_openapi(
                title=app.title,
                version=app.version,
                summary=app.summary,
                description=app.description,
                routes=app.routes,
            )
            _errors(document)
            _metrics(document)
            _examples(document)
            _links(document)
            _service_bounds(document, settings)
            app.openapi_schema = document
        return app.openapi_schema

    app.openapi = openapi
