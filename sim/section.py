"""The base of every scenario section (``net``, ``target``, ...): unknown fields and non-finite numbers are
refused at the field, and so is a boolean or a string where a number is expected, in a vector too (pydantic's lax
mode reads ``true`` as 1 and ``"20"`` as 20, against the OpenAPI document's number)."""

from __future__ import annotations

from functools import cache
from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator

from sim.errors import field_error
from sim.field_range import is_integer, is_number, is_number_sequence


class Section(BaseModel):
    # NaN and infinities are refused at the field (a comparison with NaN passes every bound).
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _numbers_are_numbers(cls, data: Any) -> Any:
        """pydantic reads ``true`` as 1 for a number: ``"bullets": {"speed": true}`` ran at 1 m/s; and a vector's
        ``false`` as 0 and a number's ``"20"`` as 20 (both found by the fuzzer)."""
        if isinstance(data, dict):
            numbers, vectors = _number_fields(cls)
            for name, value in data.items():
                if name in numbers and _not_a_number(value):
                    raise field_error(cls.__name__, name, f"must be {numbers[name]}, not {_shown(value)}", value)
                if name in vectors and isinstance(value, list | tuple):
                    for index, item in enumerate(value):
                        if _not_a_number(item):
                            raise field_error(cls.__name__, (name, index), f"must be a number, not {_shown(item)}",
                                              item)
        return data


def _not_a_number(value: Any) -> bool:
    return isinstance(value, bool | str)


def _shown(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else f"a string ({value[:20]!r})"


@cache
def _number_fields(section: type[Section]) -> tuple[dict[str, str], frozenset[str]]:
    """The names of ``section``'s fields that take a number (each with what it takes: "an integer" or "a number"),
    and of those that take a vector of numbers, kept per class: each given field's type was looked up
    at every validation. A scenario with every field given (``Scenario().model_dump()``, what a campaign's member
    is validated from): 66 -> 29 us per validation (medians of 5 x 2,000, twice, alternating; twenty-fifth
    session); checking a campaign of 10,000 Monte Carlo members 1.95 -> 1.7 s."""
    fields = section.model_fields.items()
    return ({name: "an integer" if is_integer(field.annotation) else "a number"
             for name, field in fields if is_number(field.annotation)},
            frozenset(name for name, field in fields if is_number_sequence(field.annotation)))
