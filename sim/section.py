"""The base of every scenario section (``net``, ``target``, ...): unknown fields and non-finite numbers are
refused at the field, and so is a boolean where a number is expected."""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator

from sim.errors import field_error


def _is_number(annotation: Any) -> bool:
    """Whether a field's type is a number (``int``, ``float``, or either or None)."""
    if annotation in (int, float):
        return True
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
        return bool(arguments) and all(a in (int, float) for a in arguments)
    return False


class Section(BaseModel):
    # NaN and infinities are refused at the field (a comparison with NaN passes every bound).
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, data: Any) -> Any:
        """pydantic reads ``true`` as 1 for a number: ``"bullets": {"speed": true}`` ran at 1 m/s."""
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name) if isinstance(name, str) else None
                if isinstance(value, bool) and field is not None and _is_number(field.annotation):
                    raise field_error(cls.__name__, name, f"must be a number, not {str(value).lower()}", value)
        return data
