"""The service's work limits (settings ``TETHERNET_MAX_*``, tighter than ``sim/limits.py``) and the
engine's start-up checks, applied before anything is queued."""

from __future__ import annotations

import sim
from app.core.config import Settings
from app.core.errors import Problem
from sim import Scenario, ScenarioError


def _beyond(field: str, message: str) -> Problem:
    return Problem(
        422,
        "Beyond the work limits",
        f"{field}: {message}",
        kind="work-limit",
        field=field,
        errors=[{"field": field, "message": message, "type": "work_limit"}],
    )


def check_work_limits(scenario: Scenario, settings: Settings) -> None:
    """Raise a 422 :class:`Problem` naming the field if the scenario asks for more work than allowed."""
    net, numerics = scenario.net, scenario.numerics
    if net.knots_per_side > settings.max_knots_per_side:
        raise _beyond(
            "net.knots_per_side",
            f"{net.knots_per_side} is above this service's limit; allowed: 2 to {settings.max_knots_per_side}",
        )
    if net.segments_per_cable > settings.max_segments_per_cable:
        raise _beyond(
            "net.segments_per_cable",
            f"{net.segments_per_cable} is above this service's limit; allowed: 1 to {settings.max_segments_per_cable}",
        )
    if numerics.t_end > settings.max_t_end:
        raise _beyond(
            "numerics.t_end",
            f"{numerics.t_end:g} s is above this service's limit; allowed: (0, {settings.max_t_end:g}] s",
        )
    if numerics.snapshot_count > settings.max_snapshots:
        raise _beyond(
            "numerics.snapshot_count",
            f"{numerics.snapshot_count} is above this service's limit; allowed: 0 to {settings.max_snapshots}",
        )
    check_output_limits(scenario, settings)
    engine = scenario.engine_object()
    work = engine.work(scenario)
    if work.core_seconds > settings.max_run_core_seconds:
        raise _beyond(
            engine.work_fields[0],
            f"the run needs an estimated {work.core_seconds:.3g} core-seconds ({scenario.engine} engine, up to "
            f"numerics.t_end), above this service's limit of {settings.max_run_core_seconds:.3g}: "
            f"{engine.work_advice()}",
        )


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
