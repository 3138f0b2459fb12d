"""A model of query parameters read by pydantic alone, documented by FastAPI.

FastAPI reads a query model (``Annotated[Model, Query()]``) field by field on every request, asking of each
field's annotation whether it is a sequence: for the 60 filters of ``GET /v1/simulations`` that took 498 us per
request, ``Model.model_validate`` of the same query 4 us (in process, twenty-fifth session; FastAPI 0.168). The
list of runs is what the dashboard polls. :func:`query_model` gives the route a dependency that validates the
query in one call, raising the error FastAPI raises (so the answer is the same 422, each error at
``("query", field)``), and the OpenAPI parameters FastAPI itself writes for the model, for the route's
``openapi_extra``.
"""

from dataclasses import dataclass
from typing import Annotated, Any, Generic, TypeVar

from fastapi import FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError

from sim.field_range import with_ranges

M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class QueryModel(Generic[M]):
    """``dependency`` for ``Depends``, ``openapi_extra`` for the route's decorator."""

    dependency: Any
    openapi_extra: dict


def query_model(model: type[M]) -> QueryModel[M]:
    async def dependency(request: Request) -> M:  # on the event loop: no I/O
        try:
            return model.model_validate(dict(request.query_params))  # the last of a repeated key, as FastAPI
        except ValidationError as error:  # each crossed bound told with its field's whole range, as elsewhere
            items = with_ranges(model, error).errors(include_url=False)
            raise RequestValidationError([{**item, "loc": ("query", *item["loc"])} for item in items]) from None

    dependency.__name__ = f"{model.__name__}_from_query"
    return QueryModel(dependency=dependency, openapi_extra={"parameters": _documented_parameters(model)})


def _documented_parameters(model: type[BaseModel]) -> list[dict]:
    """The parameters FastAPI documents for ``Annotated[model, Query()]``, from a route of a probe app."""
    probe = FastAPI()

    @probe.get("/")  # the annotation evaluated here (no ``from __future__ import annotations`` in this module)
    def documented(query: Annotated[model, Query()]) -> None: ...

    return probe.openapi()["paths"]["/"]["get"]["parameters"]
