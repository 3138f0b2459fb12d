"""Errors the library raises for callers to report."""

from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError


class ScenarioError(ValueError):
    """A scenario that validates field by field but cannot be run as given.

    ``field`` is the dotted path of the input to change (``numerics.time_step``), ``message`` says why
    and what range is allowed.
    """

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class SimulationError(RuntimeError):
    """A run that failed numerically (NaN, runaway energy): never a silent bad result."""

    def __init__(self, message: str, time: float | None = None):
        super().__init__(message if time is None else f"{message} (at t = {time:.6g} s)")
        self.time = time


VALUE_ERROR_PREFIX = "Value error, "
"""What pydantic puts before the message of a ``ValueError`` raised in a validator."""


def validation_message(item: dict) -> str:
    """The message of one item of ``pydantic.ValidationError.errors()``, without pydantic's "Value error, "
    prefix (the CLI, the API and the settings tell the field beside it)."""
    return str(item["msg"]).removeprefix(VALUE_ERROR_PREFIX)


def field_error(model: str, path: str | tuple[str | int, ...], message: str, value: Any) -> ValidationError:
    """A validation error located at ``path`` (dotted, or the location's parts, relative to the model), so that a
    check of the whole model still names the input to change (a plain ValueError would name the model itself)."""
    detail = InitErrorDetails(
        type=PydanticCustomError("value_error", "{message}", {"message": message}),
        loc=tuple(path.split(".")) if isinstance(path, str) else path,
        input=value,
    )
    return ValidationError.from_exception_data(model, [detail])
