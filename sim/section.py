"""The base of every scenario section (``net``, ``target``, ...): unknown fields and non-finite numbers are
refused at the field, and so is a boolean where a number is expected."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator

from sim.errors import field_error
from sim.field_range import is_number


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
                if isinstance(value, bool) and field is not None and is_number(field.annotation):
                    raise field_error(cls.__name__, name, f"must be a number, not {str(value).lower()}", value)
        return data
