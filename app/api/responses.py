"""A response body serialized once. A route that returns a model lets FastAPI validate it again against the
route's ``response_model`` before serializing it, and for a plain ``def`` route in one more trip through the
thread pool (one of the changes that together took a GET from 2.5 to 1.5 ms of CPU, bench/api_load.py's
second pass). The routes here build the model themselves (validated once), so they return its JSON;
``response_model`` stays for the OpenAPI document."""

from __future__ import annotations

from collections.abc import Mapping

from fastapi import Response
from pydantic import BaseModel


def json_response(model: BaseModel, status_code: int = 200, headers: Mapping[str, str] | None = None) -> Response:
    """``model`` as ``application/json`` (pydantic's serializer, as FastAPI's own for a ``response_model``)."""
    return Response(model.model_dump_json(), status_code=status_code, headers=headers, media_type="application/json")
