"""The base of every scenario section (``net``, ``target``, ...): unknown fields and non-finite numbers are
refused at the field, and so is a boolean where a number is expected."""

from __future__ import annotations

from functools import cache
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
            numbers = _number_fields(cls)
            for name, value in data.items():
                if isinstance(value, bool) and name in numbers:
                    raise field_error(cls.__name__, name, f"must be a number, not {str(value).lower()}", value)
        return data


@cache
def _number_fields(section: type[Section]) -> frozenset[str]:
    """The names of ``section``'s fields that take a number, kept per class: each given field's type was looked up
    at every validation. A scenario with every field given (``Scenario().model_dump()``, what a campaign's member
    is validated from): 66 -> 29 us per validation (medians of 5 x 2,000, twice, alternating; twenty-fifth
    session); checking a campaign of 10,000 Monte Carlo members 1.95 -> 1.7 s."""
    return frozenset(name for name, field in section.model_fields.items() if is_number(field.annotation))
