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
    engine = scenario.engine_object()
    work = engine.work(scenario)
    if work.core_seconds > settings.max_run_core_seconds:
        raise _beyond(
            engine.work_fields[0],
            f"the run needs an estimated {work.core_seconds:.3g} core-seconds ({scenario.engine} engine, up to "
            f"numerics.t_end), above this service's limit of {settings.max_run_core_seconds:.3g}: "
            f"{engine.work_advice()}",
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
