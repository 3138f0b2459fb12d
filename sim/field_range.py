"""The allowed range of a model's bounded number, read from its pydantic constraints, so that a bound error
names the whole range and the unit ("Input should be greater than 0; allowed: (0, 200] m/s") at the Python
API, the CLI and over HTTP alike: pydantic's own message gives only the bound that was crossed."""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any

import annotated_types
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import InitErrorDetails, PydanticCustomError

BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")
"""pydantic's error types of a crossed bound."""

_UNIT = re.compile(r"\[([^\],]+)\]")


def allowed_range(model: type[BaseModel], loc: Sequence[str | int]) -> str | None:
    """The allowed range of the number at ``loc`` (pydantic's error location, relative to ``model``) with
    its unit from the field's description: ``"(0, 200] m/s"``, ``"2 to 101"``, ``">= 0 m"``; None if ``loc``
    does not lead to a bounded number. Parts that name no field (the tag of a discriminated union) are
    skipped."""
    candidates: list[type[BaseModel]] = [model]
    annotation: Any = None
    field: FieldInfo | None = None
    element = False
    for part in loc:
        if isinstance(part, int):
            annotation, element = _element(annotation, part), True
            candidates = _models(annotation)
            continue
        owner = next((candidate for candidate in candidates if part in candidate.model_fields), None)
        if owner is None:
            continue
        field = owner.model_fields[part]
        annotation, element = field.annotation, False
        candidates = _models(annotation)
    if field is None:
        return None
    if not element:
        return range_of(field)
    return _format(_constraints(annotation), _base_type(annotation), _unit(field.description or ""))


def range_of(field: FieldInfo) -> str | None:
    """The allowed range of a bounded number's field, as :func:`allowed_range` says it (a query parameter's, for
    instance); None if it has no bound."""
    return _format(list(field.metadata), _base_type(field.annotation), _unit(field.description or ""))


def told_with_range(item: dict[str, Any], span_of: Callable[[], str | None]) -> str:
    """The message of the validation error ``item`` followed by its field's allowed range (``span_of()``, asked
    only then) if it is a crossed bound or a non-finite number (no bound decides on NaN) and does not give the
    range already; else the message as it is. One rule for a body's fields and a request's parameters."""
    message = item.get("msg", "")
    if item.get("type") in (*BOUND_ERRORS, "finite_number") and "allowed:" not in message:
        span = span_of()
        if span is not None:
            return f"{message}; allowed: {span}"
    return message


def with_ranges(model: type[BaseModel], error: ValidationError) -> ValidationError:
    """``error`` with each message :func:`told_with_range` completes (types, locations and inputs kept);
    ``error`` itself if none is."""
    details: list[InitErrorDetails] = []
    changed = False
    for item in error.errors():
        message = told_with_range(item, lambda item=item: allowed_range(model, item["loc"]))
        changed = changed or message != item["msg"]
        detail = InitErrorDetails(type=PydanticCustomError(item["type"], message, item.get("ctx")), loc=item["loc"])
        if "input" in item:
            detail["input"] = item["input"]
        details.append(detail)
    if not changed:
        return error
    return ValidationError.from_exception_data(error.title, details)


def _members(annotation: Any) -> tuple:
    if typing.get_origin(annotation) is typing.Annotated:
        return _members(typing.get_args(annotation)[0])
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return tuple(member for arg in typing.get_args(annotation) for member in _members(arg))
    return (annotation,)


def is_number(annotation: Any) -> bool:
    """Whether a field's type is a number: ``int`` or ``float``, optional or not."""
    members = [member for member in _members(annotation) if member is not type(None)]
    return bool(members) and all(member in (int, float) for member in members)


def is_integer(annotation: Any) -> bool:
    """Whether a field's type is an integer, optional or not."""
    return [member for member in _members(annotation) if member is not type(None)] == [int]


def is_number_sequence(annotation: Any) -> bool:
    """Whether a field's type is a tuple or list of numbers (a vector), optional or not."""
    for member in _members(annotation):
        if typing.get_origin(member) in (tuple, list):
            items = [arg for arg in typing.get_args(member) if arg is not Ellipsis]
            if items and all(is_number(arg) for arg in items):
                return True
    return False


def _models(annotation: Any) -> list[type[BaseModel]]:
    found = []
    for member in _members(annotation):
        if isinstance(member, type) and issubclass(member, BaseModel):
            found.append(member)
        elif typing.get_origin(member) in (list, tuple, dict):
            found.extend(model for arg in typing.get_args(member) for model in _models(arg))
    return found


def _element(annotation: Any, index: int) -> Any:
    """The annotation of item ``index`` of the list or tuple ``annotation``."""
    for member in _members(annotation):
        origin, args = typing.get_origin(member), typing.get_args(member)
        if origin is list and args:
            return args[0]
        if origin is tuple and args:
            return args[0] if args[-1] is Ellipsis else args[min(index, len(args) - 1)]
    return None


def _constraints(annotation: Any) -> list:
    if typing.get_origin(annotation) is not typing.Annotated:
        return []
    found = []
    for extra in typing.get_args(annotation)[1:]:
        found.extend(extra.metadata if isinstance(extra, FieldInfo) else [extra])
    return found


def _base_type(annotation: Any) -> Any:
    numbers = [member for member in _members(annotation) if member in (int, float)]
    return numbers[0] if numbers else float


def _unit(description: str) -> str:
    match = _UNIT.search(description)
    return "" if match is None or match.group(1).strip() == "-" else " " + match.group(1).strip()


def _format(constraints: list, number: Any, unit: str) -> str | None:
    low = high = None
    low_open = high_open = False
    for constraint in constraints:
        if isinstance(constraint, annotated_types.Gt):
            low, low_open = constraint.gt, True
        elif isinstance(constraint, annotated_types.Ge):
            low, low_open = constraint.ge, False
        elif isinstance(constraint, annotated_types.Lt):
            high, high_open = constraint.lt, True
        elif isinstance(constraint, annotated_types.Le):
            high, high_open = constraint.le, False
    if low is None and high is None:
        return None
    if number is int and not low_open and not high_open:
        if low is not None and high is not None:
            return f"{low} to {high}{unit}"
        return f"at least {low}{unit}" if high is None else f"at most {high}{unit}"
    if low is not None and high is not None:
        return f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}{unit}"
    if high is None:
        return f"{'>' if low_open else '>='} {low:g}{unit}"
    return f"{'<' if high_open else '<='} {high:g}{unit}"
