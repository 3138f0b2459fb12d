"""Running one campaign member and laying out the results table (one row per member).

A row holds ``member`` (index), ``status`` (``succeeded`` or ``failed``), ``sweep`` (the swept path of a
one-at-a-time member), the member's value of every varied input (column named by the dotted path; a
material by its name), every scalar output of :class:`sim.Metrics` (column named by the metric; the
centre-of-mass velocity split into ``com_velocity_x/y/z``), ``error`` (why a failed member failed) and
``wall_time`` [s]. The same layout is used by the local runner, the worker and the service's exports.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterable, Sequence
from typing import Any

from sim.campaign.designs import Member
from sim.result import Metrics
from sim.scenario import Scenario


def _output_columns() -> list[str]:
    columns = []
    for name, info in Metrics.model_fields.items():
        if getattr(info.annotation, "__origin__", None) is tuple:
            columns.extend(f"{name}_{axis}" for axis in "xyz")
        else:
            columns.append(name)
    return columns


OUTPUT_COLUMNS: list[str] = _output_columns()
"""Scalar outputs in the results table, in :class:`sim.Metrics` order."""


def scalar_outputs(metrics: Metrics | dict[str, Any]) -> dict[str, Any]:
    """The metrics as flat scalar columns (tuples split per axis)."""
    data = metrics.model_dump(mode="json") if isinstance(metrics, Metrics) else dict(metrics)
    out: dict[str, Any] = {}
    for name, value in data.items():
        if isinstance(value, list | tuple):
            for axis, component in zip("xyz", value, strict=False):
                out[f"{name}_{axis}"] = component
        else:
            out[name] = value
    return out


def outcome_of(result) -> dict[str, Any]:
    """The outcome of one member from what :func:`sim.simulate` or :func:`sim.simulate_batch` gave for it (a
    :class:`sim.SimulationResult`, or the exception): ``{"status", "outputs", "error", "wall_time"}``,
    ``outputs`` the scalar outputs (empty when failed), ``error`` ``"<ExceptionType>: <message>"`` when
    failed, ``wall_time`` the member's time [s]: every run its result took (the accuracy guarantee's companion,
    refinements, verification; ``RunStats.spent_wall_time``), 0 for a member that failed before it started."""
    if isinstance(result, BaseException):
        return {"status": "failed", "outputs": {}, "error": f"{type(result).__name__}: {result}",
                "wall_time": 0.0}
    return {"status": "succeeded", "outputs": scalar_outputs(result.metrics), "error": None,
            "wall_time": result.stats.spent_wall_time}


def run_member(scenario: Scenario) -> dict[str, Any]:
    """Simulate one member alone; never raises for a failing run. Returns its :func:`outcome_of`."""
    from sim.simulation import simulate

    started = time.perf_counter()
    try:
        return outcome_of(simulate(scenario))
    except Exception as error:  # noqa: BLE001 - a failed member is recorded, never fatal to the campaign
        return {**outcome_of(error), "wall_time": time.perf_counter() - started}


def member_row(member: Member, outcome: dict[str, Any] | None, varied_paths: Sequence[str]) -> dict[str, Any]:
    """One results-table row of a design member; ``outcome`` None for a member that has not run."""
    return results_row(member.index, member.sweep, member.inputs, outcome, varied_paths)


def results_row(index: int, sweep: str | None, inputs: dict[str, Any], outcome: dict[str, Any] | None,
                varied_paths: Sequence[str]) -> dict[str, Any]:
    """The one builder of a results-table row (local runs and the service's stored members alike):
    ``outcome`` as from :func:`outcome_of`, None for a member that has not run (status ``queued``)."""
    outcome = outcome or {"status": "queued", "outputs": {}, "error": None, "wall_time": None}
    row: dict[str, Any] = {"member": index, "status": outcome["status"], "sweep": sweep}
    for path in varied_paths:
        row[path] = inputs.get(path)
    outputs = outcome.get("outputs") or {}
    for column in OUTPUT_COLUMNS:
        row[column] = outputs.get(column)
    row["error"] = outcome.get("error")
    row["wall_time"] = outcome.get("wall_time")
    return row


def table_columns(varied_paths: Sequence[str]) -> list[str]:
    """Column order of the results table."""
    return ["member", "status", "sweep", *varied_paths, *OUTPUT_COLUMNS, "error", "wall_time"]


FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
"""First characters that make a spreadsheet read a cell as a formula (CSV injection)."""


def csv_safe(value: Any) -> Any:
    """A CSV cell: None as empty, a text that a spreadsheet would run as a formula (``=1+2``, ``@SUM``,
    ``-cmd``) prefixed with ``'`` so that it shows as text; numbers unchanged; a mapping or a list (the
    metrics' ``estimated_error`` and ``numerical_error``) as JSON, which a script reading the table can parse
    (Python's repr of a dict, with its single quotes, is not JSON)."""
    if value is None:
        return ""
    if isinstance(value, dict | list | tuple):
        return json.dumps(value, allow_nan=True)
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return value


def to_csv(rows: Iterable[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """The one CSV writer of results and sensitivity tables (files and HTTP answers alike): header from
    ``columns``, or every key in first-seen order; cells through :func:`csv_safe`; keys outside ``columns``
    ignored."""
    rows = list(rows)
    if columns is None:
        columns = []
        for row in rows:
            columns.extend(key for key in row if key not in columns)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: csv_safe(value) for key, value in row.items()})
    return buffer.getvalue()


def write_csv(path: str, rows: Iterable[dict[str, Any]], columns: Sequence[str] | None = None) -> int:
    """Write :func:`to_csv` of the rows to ``path``; returns the row count."""
    rows = list(rows)
    with open(path, "w", newline="", encoding="utf-8") as handle:
        handle.write(to_csv(rows, columns))
    return len(rows)
