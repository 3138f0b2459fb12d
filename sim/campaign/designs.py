"""Campaign designs: the public request contract of a batch study and its expansion into members.

A campaign is ``{"name": ..., "base": SCENARIO, "design": DESIGN}``. The design names the inputs it varies
by the scenario's dotted paths (``bullets.speed``, ``net.material``, ...) and is one of

- ``grid``: full factorial over listed values,
  ``{"kind": "grid", "parameters": {PATH: [values]}}``;
- ``one_at_a_time``: each path swept alone while the others stay at the base (the paper's univariate
  study), repeated for every combination of ``for_each`` values,
  ``{"kind": "one_at_a_time", "sweeps": {PATH: [values]}, "for_each": {PATH: [values]}}``;
- ``monte_carlo``: independent draws from a distribution per path,
  ``{"kind": "monte_carlo", "samples": N, "seed": S, "distributions": {PATH: {"normal": {...}}}}``;
- ``latin_hypercube``: a Latin hypercube over ranges,
  ``{"kind": "latin_hypercube", "samples": N, "seed": S, "ranges": {PATH: [low, high]}}``.

Sampled designs (``monte_carlo``, ``latin_hypercube``) also accept ``for_each``; the same samples are then
repeated for each combination (common random numbers, so groups compare without sampling noise).

:meth:`CampaignSpec.expand` turns a spec into :class:`Member` s: the overrides to apply to the base and the
member's values of every varied input. Expansion is deterministic: the same spec and seed give the same
members, value for value (``numpy.random.Generator`` PCG64 seeded with ``seed``;
``scipy.stats.qmc.LatinHypercube`` drawing from that generator). Every member is validated against the
:class:`~sim.scenario.Scenario`, and the campaign's size (member count, then total work in node-steps) is
checked against :class:`CampaignLimits` before anything runs.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from sim.errors import validation_message
from sim.field_range import allowed_range, with_ranges
from sim.scenario import Scenario, _model_of, get_path
from sim.section import Section

MAX_CAMPAIGN_MEMBERS = 20_000
"""Most members one campaign may have [-]."""

MAX_CAMPAIGN_NODE_STEPS = 1.0e11
"""Most total work of one campaign, the sum of its members' ``Scenario.node_steps()`` [-]: about 27,000
default runs to ``t_end`` = 3 s (runs that stop after the first expansion do about a third of that)."""

MAX_VALUES_PER_PATH = 1_000
"""Most listed values of one path in a grid, sweep or ``for_each`` [-]."""


class CampaignError(ValueError):
    """A campaign that cannot be expanded or run as given.

    ``field`` locates the offending part of the request (``design.sweeps.bullets.speed[3]``,
    ``design.samples``), ``member`` is the index of the member concerned if there is one, and
    ``message`` says what is wrong and what is allowed.
    """

    def __init__(self, field: str, message: str, member: int | None = None, cause: dict | None = None):
        where = field if member is None else f"{field} (member {member})"
        super().__init__(f"{where}: {message}")
        self.field = field
        self.message = message
        self.member = member
        self.cause = cause
        """The member scenario's first validation error ``{field, message, type, input}``, if that is why."""


@dataclass(frozen=True)
class CampaignLimits:
    """Size limits a campaign is checked against before it runs; a service may set tighter ones."""

    max_members: int = MAX_CAMPAIGN_MEMBERS
    max_node_steps: float = MAX_CAMPAIGN_NODE_STEPS


# --------------------------------------------------------------------------------------------------- paths


def scenario_field(path: str) -> Any:
    """The pydantic ``FieldInfo`` of a dotted scenario path; ``ValueError`` naming the path if unknown.

    A path must end at a value (``bullets.speed``) or at a whole section given as an object
    (``net.material`` takes a name or a custom material object).
    """
    if not isinstance(path, str) or not path:
        raise ValueError("a parameter path must be a non-empty dotted string such as 'bullets.speed'")
    model: type[BaseModel] | None = Scenario
    info = None
    parts = path.split(".")
    for depth, part in enumerate(parts):
        if model is None:
            raise ValueError(f"unknown parameter {path!r}: {'.'.join(parts[:depth])} is not a section")
        if part not in model.model_fields:
            where = ".".join(parts[:depth]) or "the scenario"
            allowed = ", ".join(model.model_fields)
            raise ValueError(f"unknown parameter {path!r}: {where} has no field {part!r} (fields: {allowed})")
        info = model.model_fields[part]
        model = _model_of(info.annotation) if depth < len(parts) - 1 else None
    return info


def _is_integer_field(path: str) -> bool:
    annotation = scenario_field(path).annotation
    return annotation is int


def _is_numeric_field(path: str) -> bool:
    annotation = scenario_field(path).annotation
    if annotation in (int, float):
        return True
    return float in getattr(annotation, "__args__", ()) or int in getattr(annotation, "__args__", ())


def _check_paths(paths: Any, numeric: bool = False) -> None:
    for path in paths:
        scenario_field(path)
        if numeric and not _is_numeric_field(path):
            raise ValueError(f"{path!r} is not a number and cannot be sampled; list its values in for_each")


def display_value(value: Any) -> Any:
    """A table-friendly form of an input value: a material (or any named object) by its name."""
    if isinstance(value, dict) and "name" in value:
        return value["name"]
    if isinstance(value, BaseModel) and hasattr(value, "name"):
        return value.name
    return value


# ------------------------------------------------------------------------------------------------- designs


class _Strict(Section):
    """A design's part: as a scenario's section (unknown fields, non-finite numbers, a boolean or a string for a
    number refused at the field), with each crossed bound told its whole range."""

    @model_validator(mode="wrap")
    @classmethod
    def _ranges(cls, data: Any, handler: Any):
        """A crossed bound's message gets the field's allowed range (:mod:`sim.field_range`)."""
        try:
            return handler(data)
        except ValidationError as error:
            raise with_ranges(cls, error) from None


Values = Annotated[list[Any], Field(min_length=1, max_length=MAX_VALUES_PER_PATH)]


class _ForEach(_Strict):
    for_each: dict[str, Values] = Field(
        default_factory=dict,
        description="Repeat the whole design for every combination of these values, e.g. "
        '{"net.material": ["spectra", "kevlar", "zylon", "carbon_fibre"]}',
    )

    @field_validator("for_each")
    @classmethod
    def _for_each_paths(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        _check_paths(value)
        return value

    def groups(self) -> list[dict[str, Any]]:
        """Every combination of the ``for_each`` values, in listed order (one empty group without any)."""
        paths = list(self.for_each)
        return [dict(zip(paths, combo, strict=True)) for combo in itertools.product(*self.for_each.values())]

    def group_count(self) -> int:
        return math.prod(len(values) for values in self.for_each.values())

    def _no_overlap(self, varied: list[str], what: str) -> None:
        both = sorted(set(varied) & set(self.for_each))
        if both:
            raise ValueError(f"{', '.join(both)} cannot be both in {what} and in for_each")


class GridDesign(_Strict):
    """Full factorial over listed values: every combination of every path's values."""

    kind: Literal["grid"]
    parameters: dict[str, Values] = Field(
        ..., min_length=1, description="Values of each varied path, e.g. {\"bullets.speed\": [10, 20]}"
    )

    @field_validator("parameters")
    @classmethod
    def _paths(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        _check_paths(value)
        return value

    def varied_paths(self) -> list[str]:
        return list(self.parameters)

    def member_count(self) -> int:
        return math.prod(len(values) for values in self.parameters.values())


class OneAtATimeDesign(_ForEach):
    """Univariate sweeps: each path varied alone around the base, repeated per ``for_each`` group.

    Members are ordered group by group, then sweep by sweep in the listed order, then value by value. A
    member at the base point appears once in every sweep that lists the base value, so that each sweep is
    complete on its own. The sensitivity ``D`` of a sweep is taken between its first and last listed value.
    """

    kind: Literal["one_at_a_time"]
    sweeps: dict[str, Annotated[list[Any], Field(min_length=2, max_length=MAX_VALUES_PER_PATH)]] = Field(
        ...,
        min_length=1,
        description="Values of each swept path (at least two: the sweep's ends are the first and last), "
        'e.g. {"bullets.speed": [10, 13, 16, 19, 22, 25, 28]}',
    )

    @field_validator("sweeps")
    @classmethod
    def _paths(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        _check_paths(value)
        return value

    @model_validator(mode="after")
    def _disjoint(self) -> OneAtATimeDesign:
        self._no_overlap(list(self.sweeps), "sweeps")
        return self

    def varied_paths(self) -> list[str]:
        return list(self.for_each) + [p for p in self.sweeps if p not in self.for_each]

    def member_count(self) -> int:
        return self.group_count() * sum(len(values) for values in self.sweeps.values())


class Normal(_Strict):
    mean: float = Field(..., description="Mean, in the unit of the path")
    std: float = Field(..., gt=0.0, description="Standard deviation, in the unit of the path")


class Uniform(_Strict):
    low: float = Field(..., description="Lower bound, in the unit of the path")
    high: float = Field(..., description="Upper bound, in the unit of the path")

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high:g}) must be above low ({self.low:g})")
        return self


class TruncatedNormal(_Strict):
    mean: float = Field(..., description="Mean of the untruncated normal, in the unit of the path")
    std: float = Field(..., gt=0.0, description="Standard deviation of the untruncated normal")
    low: float = Field(..., description="Lower truncation bound, in the unit of the path")
    high: float = Field(..., description="Upper truncation bound, in the unit of the path")

    @model_validator(mode="after")
    def _ordered(self) -> TruncatedNormal:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high:g}) must be above low ({self.low:g})")
        return self


class Distribution(_Strict):
    """Exactly one of ``normal``, ``uniform``, ``truncated_normal``."""

    normal: Normal | None = None
    uniform: Uniform | None = None
    truncated_normal: TruncatedNormal | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Distribution:
        given = [name for name in ("normal", "uniform", "truncated_normal") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one distribution: {\"normal\": {mean, std}}, {\"uniform\": {low, high}} or "
                "{\"truncated_normal\": {mean, std, low, high}}"
            )
        return self

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` independent draws, shape (n,)."""
        if self.normal is not None:
            return rng.normal(self.normal.mean, self.normal.std, size=n)
        if self.uniform is not None:
            return rng.uniform(self.uniform.low, self.uniform.high, size=n)
        from scipy.stats import truncnorm

        t = self.truncated_normal
        assert t is not None
        a, b = (t.low - t.mean) / t.std, (t.high - t.mean) / t.std
        return truncnorm.rvs(a, b, loc=t.mean, scale=t.std, size=n, random_state=rng)


Samples = Annotated[int, Field(ge=1, le=MAX_CAMPAIGN_MEMBERS, description="Number of sampled points [-]")]
Seed = Annotated[int, Field(ge=0, le=2**63 - 1, description="Seed of the random generator [-]")]


class MonteCarloDesign(_ForEach):
    """Independent random draws, one distribution per path (paths drawn in listed order)."""

    kind: Literal["monte_carlo"]
    samples: Samples
    seed: Seed = 0
    distributions: dict[str, Distribution] = Field(..., min_length=1)

    @field_validator("distributions")
    @classmethod
    def _paths(cls, value: dict[str, Distribution]) -> dict[str, Distribution]:
        _check_paths(value, numeric=True)
        return value

    @model_validator(mode="after")
    def _disjoint(self) -> MonteCarloDesign:
        self._no_overlap(list(self.distributions), "distributions")
        return self

    def varied_paths(self) -> list[str]:
        return list(self.for_each) + list(self.distributions)

    def member_count(self) -> int:
        return self.group_count() * self.samples

    def points(self) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        drawn = {}
        for path, dist in self.distributions.items():
            try:
                with np.errstate(over="ignore", invalid="ignore"):
                    drawn[path] = dist.sample(rng, self.samples)
            except (OverflowError, ValueError) as error:  # numpy's and scipy's refusals of spans beyond floats
                reason = str(error).split(". ")[0]
                raise CampaignError(f"design.distributions.{path}", _not_drawable(path, reason)) from error
            _check_drawn(f"design.distributions.{path}", path, drawn[path])
        return drawn


class LatinHypercubeDesign(_ForEach):
    """A Latin hypercube over ``[low, high]`` per path: each range cut into ``samples`` equal strata, one
    point per stratum and path (scipy's ``LatinHypercube``, randomised within strata)."""

    kind: Literal["latin_hypercube"]
    samples: Samples
    seed: Seed = 0
    ranges: dict[str, Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        ..., min_length=1, description="[low, high] of each path, in the unit of the path"
    )

    @field_validator("ranges", mode="before")
    @classmethod
    def _numbers(cls, value: Any) -> Any:
        """The ends of each range are numbers, as a scenario's (``sim.section``): pydantic read ``true`` as 1."""
        if isinstance(value, dict):
            for path, ends in value.items():
                if isinstance(ends, list | tuple) and any(isinstance(end, bool | str) for end in ends):
                    raise ValueError(f"{path}: the ends of a range must be numbers, not {ends!r}"[:200])
        return value

    @field_validator("ranges")
    @classmethod
    def _paths(cls, value: dict[str, list[float]]) -> dict[str, list[float]]:
        _check_paths(value, numeric=True)
        for path, (low, high) in value.items():
            if not high > low:
                raise ValueError(f"{path}: high ({high:g}) must be above low ({low:g})")
        return value

    @model_validator(mode="after")
    def _disjoint(self) -> LatinHypercubeDesign:
        self._no_overlap(list(self.ranges), "ranges")
        return self

    def varied_paths(self) -> list[str]:
        return list(self.for_each) + list(self.ranges)

    def member_count(self) -> int:
        return self.group_count() * self.samples

    def points(self) -> dict[str, np.ndarray]:
        from scipy.stats import qmc

        rng = np.random.default_rng(self.seed)
        unit = qmc.LatinHypercube(d=len(self.ranges), rng=rng).random(self.samples)
        low = np.array([r[0] for r in self.ranges.values()])
        high = np.array([r[1] for r in self.ranges.values()])
        with np.errstate(over="ignore", invalid="ignore"):
            scaled = qmc.scale(unit, low, high)
        points = {path: scaled[:, k] for k, path in enumerate(self.ranges)}
        for path, column in points.items():
            _check_drawn(f"design.ranges.{path}", path, column)
        return points


def _not_drawable(path: str, reason: str) -> str:
    span = allowed_range(Scenario, path.split("."))
    within = f" within the path's allowed range, {span}" if span else ""
    return f"cannot be sampled ({reason}); give bounds{within}"


def _check_drawn(field_name: str, path: str, column: np.ndarray) -> None:
    """Refuse draws that are not finite numbers (a span wider than the largest float) before a member is made of
    them: an integer path's could not even be rounded."""
    if not np.all(np.isfinite(column)):
        raise CampaignError(field_name, _not_drawable(path, "its draws are not finite numbers"))


Design = Annotated[
    GridDesign | OneAtATimeDesign | MonteCarloDesign | LatinHypercubeDesign, Field(discriminator="kind")
]

DESIGN_KINDS = ("grid", "one_at_a_time", "monte_carlo", "latin_hypercube")
"""The values of ``design.kind``."""


def field_location(loc: tuple | list) -> tuple:
    """A validation error's location as the request spells it: pydantic puts the design's discriminator
    into it (``design.monte_carlo.samples``), which is not a field; this drops it (``design.samples``)."""
    loc = list(loc)
    for k in range(len(loc) - 1):
        if loc[k] == "design" and loc[k + 1] in DESIGN_KINDS:
            del loc[k + 1]
            break
    return tuple(loc)


# ------------------------------------------------------------------------------------------------- members


@dataclass
class Member:
    """One run of a campaign.

    Attributes
    ----------
    index : position in the campaign, from 0
    overrides : dotted path -> value applied to the base scenario
    inputs : every varied path -> this member's value (materials by name), for the results table
    sweep : the swept path (one-at-a-time designs), else None
    group : the ``for_each`` values of this member (empty without ``for_each``)
    scenario : the validated scenario (not serialised)
    node_steps : the scenario's work estimate ``Scenario.node_steps()`` [-] (not serialised)
    """

    index: int
    overrides: dict[str, Any]
    inputs: dict[str, Any]
    sweep: str | None = None
    group: dict[str, Any] = field(default_factory=dict)
    scenario: Scenario | None = field(default=None, repr=False, compare=False)
    node_steps: float | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (without the scenario), as stored with a campaign's simulation rows."""
        return {
            "index": self.index,
            "overrides": self.overrides,
            "inputs": self.inputs,
            "sweep": self.sweep,
            "group": self.group,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Member:
        return cls(
            index=int(data["index"]),
            overrides=dict(data["overrides"]),
            inputs=dict(data.get("inputs", {})),
            sweep=data.get("sweep"),
            group=dict(data.get("group", {})),
        )


class CampaignSpec(_Strict):
    """The public request contract of a campaign: a name, a base scenario and a design."""

    name: str = Field(..., min_length=1, max_length=200, description="Name of the study")
    description: str | None = Field(None, max_length=5000, description="Free text")
    base: Scenario = Field(
        default_factory=Scenario, description="The scenario every member starts from; the design overrides paths"
    )
    design: Design

    def member_count(self) -> int:
        """Number of members, computed without expanding [-]."""
        return self.design.member_count()

    def varied_paths(self) -> list[str]:
        return self.design.varied_paths()

    def check_count(self, limits: CampaignLimits | None = None) -> int:
        """The member count; ``CampaignError`` on ``design`` if it is above the limit."""
        limits = limits or CampaignLimits()
        count = self.member_count()
        if count > limits.max_members:
            raise CampaignError(
                "design",
                f"the design expands to {count} members, above the limit of {limits.max_members}; "
                f"allowed: 1 to {limits.max_members}",
            )
        return count

    def expand(self, limits: CampaignLimits | None = None, validate: bool = True) -> list[Member]:
        """The members, in a deterministic order, each validated against the scenario.

        The member count is checked before anything is built, the total work (sum of
        ``Scenario.node_steps()``) once the members are validated; both raise :class:`CampaignError`.
        With ``validate=False`` members carry no scenario and the work is not checked (for re-expanding a
        campaign that was validated when it was submitted).
        """
        limits = limits or CampaignLimits()
        self.check_count(limits)
        members = list(self._raw_members())
        if not validate:
            return members
        base = self.base
        work = 0.0
        for member in members:
            member.scenario = self._validate_member(base, member)
            dumped = member.scenario.model_dump(mode="json")
            member.inputs = {path: display_value(get_path(dumped, path)) for path in self.varied_paths()}
            member.node_steps = member.scenario.node_steps()
            work += member.node_steps
        if work > limits.max_node_steps:
            raise CampaignError(
                "design",
                f"the campaign needs {work:.3g} node-steps in total (sum over members of nodes x t_end / "
                f"time_step), above the limit of {limits.max_node_steps:.3g}; reduce the member count, "
                "base.numerics.t_end or the net size",
            )
        return members

    # -- internals

    def _raw_members(self):
        design = self.design
        base_dump = self.base.model_dump(mode="json")
        paths = self.varied_paths()

        def member(index, overrides, sweep=None, group=None):
            inputs = {}
            for path in paths:
                value = overrides[path] if path in overrides else get_path(base_dump, path)
                inputs[path] = display_value(value)
            return Member(index, overrides, inputs, sweep, dict(group or {}))

        index = 0
        if isinstance(design, GridDesign):
            names = list(design.parameters)
            for combo in itertools.product(*design.parameters.values()):
                yield member(index, dict(zip(names, combo, strict=True)))
                index += 1
            return
        if isinstance(design, OneAtATimeDesign):
            for group in design.groups():
                for path, values in design.sweeps.items():
                    for value in values:
                        yield member(index, {**group, path: value}, sweep=path, group=group)
                        index += 1
            return
        points = design.points()
        integer = {path: _is_integer_field(path) for path in points}
        for group in design.groups():
            for k in range(design.samples):
                overrides = dict(group)
                for path, column in points.items():
                    value = float(column[k])
                    overrides[path] = int(round(value)) if integer[path] else value
                yield member(index, overrides, group=group)
                index += 1

    def source_field(self, path: str, member: Member) -> str:
        """Where in the request a member's value of ``path`` comes from (``design.sweeps.bullets.speed[2]``,
        ``design.ranges.bullets.mass``, or ``base.<path>`` for a path the design does not vary)."""
        design = self.design
        if path in getattr(design, "for_each", {}):
            values = design.for_each[path]
            return f"design.for_each.{path}[{_position(values, member.overrides[path])}]"
        if isinstance(design, GridDesign) and path in design.parameters:
            return f"design.parameters.{path}[{_position(design.parameters[path], member.overrides[path])}]"
        if isinstance(design, OneAtATimeDesign) and path == member.sweep:
            return f"design.sweeps.{path}[{_position(design.sweeps[path], member.overrides[path])}]"
        if isinstance(design, MonteCarloDesign) and path in design.distributions:
            return f"design.distributions.{path}"
        if isinstance(design, LatinHypercubeDesign) and path in design.ranges:
            return f"design.ranges.{path}"
        return f"base.{path}"

    def _validate_member(self, base: Scenario, member: Member) -> Scenario:
        try:
            return base.with_overrides(member.overrides)
        except ValidationError as error:
            first = error.errors()[0]
            loc = ".".join(str(part) for part in first["loc"] if not isinstance(part, int))
            # A value error inside a sub-model points at the deepest path the member set, if any.
            source = next(
                (p for p in member.overrides if loc == p or loc.startswith(p + ".") or p.startswith(loc + ".")),
                None,
            )
            if source is None and loc == "":
                source = next(iter(member.overrides), None) if len(member.overrides) == 1 else None
            where = self.source_field(source, member) if source else f"base.{loc}" if loc else "base"
            shown = ", ".join(f"{p}={_short(v)}" for p, v in member.overrides.items())
            raise CampaignError(
                where, f"member with {shown} is not a valid scenario: {loc or 'scenario'}: {validation_message(first)}",
                member=member.index,
                cause={"field": loc, "message": validation_message(first), "type": first["type"],
                       "input": first.get("input")},
            ) from None
        except ValueError as error:
            raise CampaignError("design", str(error), member=member.index) from None


def _position(values: list[Any], value: Any) -> int:
    for k, v in enumerate(values):
        if v == value:
            return k
    return -1


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    text = str(display_value(value))
    return text if len(text) <= 40 else text[:37] + "..."


def load_spec(data: dict[str, Any] | str) -> CampaignSpec:
    """A :class:`CampaignSpec` from a dict or a JSON file path (``pydantic.ValidationError`` names the field)."""
    if isinstance(data, str):
        import json

        with open(data, encoding="utf-8") as handle:
            data = json.load(handle)
    return CampaignSpec.model_validate(data)
