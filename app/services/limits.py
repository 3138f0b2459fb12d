"""The service's work limits (settings ``TETHERNET_MAX_*``, tighter than ``sim/limits.py``) and the
engine's start-up checks, applied before anything is queued."""

from __future__ import annotations

import sim
from app.core.config import Settings
from app.core.errors import WORK_LIMIT, Problem
from sim import Scenario, ScenarioError
from sim import limits as sim_limits
from sim.engines import beyond_work_limit


def _beyond(field: str, message: str) -> Problem:
    return Problem(
        422,
        "Beyond the work limits",
        f"{field}: {message}",
        kind="work-limit",
        field=field,
        errors=[{"field": field, "message": message, "type": WORK_LIMIT}],
    )


NARROWED: dict[str, tuple[str, float, str]] = {
    "net.knots_per_side": ("max_knots_per_side", 2, ""),
    "net.segments_per_cable": ("max_segments_per_cable", 1, ""),
    "numerics.t_end": ("max_t_end", 0.0, " s"),
    "numerics.snapshot_count": ("max_snapshots", 0, ""),
}
"""Scenario inputs whose bound this service narrows: dotted path -> (setting of the upper bound, lower bound,
unit). ``numerics.t_end`` excludes its lower bound 0. One message for both tiers: the model's own bound (a
request above ``sim/limits.py``) and this service's (see :func:`explain_bounds`)."""


def allowed_range(path: str, settings: Settings) -> str:
    setting, low, unit = NARROWED[path]
    high = getattr(settings, setting)
    if isinstance(high, float):
        return f"({low:g}, {high:g}]{unit}"
    return f"{low} to {high}{unit}"


def _above_limit(path: str, value: float, settings: Settings) -> bool:
    """Whether ``value`` of input ``path`` is above this service's bound on it (else below the lower one)."""
    return value > getattr(settings, NARROWED[path][0])


def _bound_message(path: str, value: float, settings: Settings) -> str:
    shown = f"{value:g}{NARROWED[path][2]}" if isinstance(value, float) else str(value)
    where = "above this service's limit" if _above_limit(path, value, settings) else "below the smallest value"
    return f"{shown} is {where}; allowed: {allowed_range(path, settings)}"


BOUND_ERRORS = ("less_than_equal", "less_than", "greater_than_equal", "greater_than")


def explain_bounds(items: list[dict], settings: Settings) -> list[dict]:
    """Validation errors (``{field, message, type, input}``) with the model's bound errors on the inputs of
    :data:`NARROWED` told as this service's range, so that 1000 knots and 40 knots answer the same
    "allowed: 2 to 31", and a run beyond the library's work limit told as beyond this service's (the same
    message as a run between the two). Either above a limit takes the type ``work_limit``, so that the
    problem's kind is the same for both tiers. A campaign's base scenario (``base.net.knots_per_side``) is
    matched too."""
    library = beyond_work_limit("the limit", sim_limits.MAX_CORE_SECONDS)
    ours = beyond_work_limit("this service's limit", settings.max_run_core_seconds)
    explained = []
    for item in items:
        if library in item.get("message", ""):  # beyond the library's limit, so beyond this service's too
            item = {**item, "message": item["message"].replace(library, ours), "type": WORK_LIMIT}
        path = next((p for p in NARROWED if item.get("field", "").endswith(p)), None)
        value = item.get("input")
        if path and item.get("type") in BOUND_ERRORS and isinstance(value, int | float) and not isinstance(
            value, bool
        ):
            item = {**item, "message": _bound_message(path, value, settings),
                    **({"type": WORK_LIMIT} if _above_limit(path, value, settings) else {})}
        explained.append(item)
    return explained


def check_narrowed_inputs(scenario: Scenario, settings: Settings, prefix: str = "") -> None:
    """Raise a 422 :class:`Problem` at the first input of :data:`NARROWED` above this service's bound on it (the
    bound the OpenAPI document gives as the input's maximum); ``prefix`` goes before the field (``base.``)."""
    values = {
        "net.knots_per_side": scenario.net.knots_per_side,
        "net.segments_per_cable": scenario.net.segments_per_cable,
        "numerics.t_end": scenario.numerics.t_end,
        "numerics.snapshot_count": scenario.numerics.snapshot_count,
    }
    for path, value in values.items():
        if _above_limit(path, value, settings):
            raise _beyond(prefix + path, _bound_message(path, value, settings))


def check_work_limits(scenario: Scenario, settings: Settings) -> None:
    """Raise a 422 :class:`Problem` naming the field if the scenario asks for more work than allowed."""
    check_narrowed_inputs(scenario, settings)
    check_output_limits(scenario, settings)
    try:
        scenario.engine_object().check_work(scenario, settings.max_run_core_seconds, "this service's limit")
    except ScenarioError as error:
        raise _beyond(error.field, error.message) from None


TIMESERIES_COLUMNS = 27
"""Float64 columns of a stored time series (time, area, area rate, centre of mass and its velocity, four
bullets, tension, strain, four energies); see ``sim.result.Result.timeseries``."""


def output_size(scenario: Scenario) -> tuple[int, int]:
    """(samples, bytes before compression) a run of ``scenario`` stores: the time series plus the
    snapshots (float32 points)."""
    numerics = scenario.numerics
    samples = int(numerics.t_end / numerics.output_interval) + 1
    points = scenario.node_count()
    if scenario.engine == "ancf":
        points = max(points, scenario.net.cable_count * scenario.ancf.elements_per_cable * 4)
    size = samples * TIMESERIES_COLUMNS * 8 + numerics.snapshot_count * points * 3 * 4
    return samples, size


def check_output_limits(scenario: Scenario, settings: Settings) -> None:
    """The run's stored output (samples, bytes) within ``TETHERNET_MAX_SAMPLES`` and
    ``TETHERNET_MAX_OUTPUT_BYTES``; the field named is ``numerics.output_interval``."""
    numerics = scenario.numerics
    samples, size = output_size(scenario)
    if samples > settings.max_samples:
        shortest = numerics.t_end / (settings.max_samples - 1)
        raise _beyond(
            "numerics.output_interval",
            f"{numerics.output_interval:g} s over numerics.t_end {numerics.t_end:g} s stores {samples} samples, "
            f"above this service's limit of {settings.max_samples}: allowed: at least {shortest:.3g} s "
            "(or a shorter numerics.t_end)",
        )
    if size > settings.max_output_bytes:
        raise _beyond(
            "numerics.output_interval",
            f"the run would store about {size / 1e6:.3g} MB of time series and snapshots, above this service's "
            f"limit of {settings.max_output_bytes / 1e6:.3g} MB: increase numerics.output_interval or reduce "
            "numerics.snapshot_count",
        )


def preflight(scenario: Scenario) -> None:
    """The engine's cheap checks (e.g. the step's stability limit), without integrating."""
    try:
        sim.preflight(scenario)
    except ScenarioError as error:
        raise Problem(
            422,
            "Scenario cannot be run",
            f"{error.field}: {error.message}",
            kind="scenario-not-runnable",
            field=error.field,
            errors=[{"field": error.field, "message": error.message, "type": "scenario_error"}],
        ) from error
    except ImportError as error:
        message = f"the {scenario.engine} engine is not available in this installation ({error})"
        raise Problem(
            422,
            "Engine not available",
            f"engine: {message}",
            kind="engine-unavailable",
            field="engine",
            errors=[{"field": "engine", "message": message, "type": "engine_unavailable"}],
        ) from error
