"""Time series and snapshots of a succeeded run, decoded from their compressed archives.

Time series are served streamed, a few thousand samples at a time, and can be paged (``offset``,
``limit`` in samples): a request never holds a whole large series as Python objects or text.
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterator

import numpy as np

from app.db import arrays

_UNITS_BY_PREFIX = (
    ("time", "s"),
    ("area_rate", "m^2/s"),
    ("area", "m^2"),
    ("com_v", "m/s"),
    ("com_", "m"),
    ("bullet", "m"),
    ("tension", "N"),
    ("strain", "-"),
    ("energy_", "J"),
)


def unit_of(column: str) -> str:
    for prefix, unit in _UNITS_BY_PREFIX:
        if column.startswith(prefix):
            return unit
    return ""


def timeseries_columns(blob: bytes) -> dict[str, np.ndarray]:
    return arrays.decode(blob)


CHUNK = 4096
"""Samples per piece of a streamed time series."""


def page_of(columns: dict[str, np.ndarray], offset: int, limit: int | None) -> tuple[int, int, int]:
    """(total samples, first, end) of the requested page."""
    total = int(len(columns["time"])) if "time" in columns else 0
    first = min(offset, total)
    end = total if limit is None else min(total, first + limit)
    return total, first, end


def timeseries_json(simulation_id: str, blob: bytes, offset: int = 0, limit: int | None = None) -> Iterator[str]:
    """The JSON document ``{simulation_id, frame, sample_count, offset, returned, units, columns}``, in
    pieces; ``columns`` holds samples ``offset`` to ``offset + limit`` of each column."""
    columns = timeseries_columns(blob)
    total, first, end = page_of(columns, offset, limit)
    head = {
        "simulation_id": simulation_id,
        "frame": "LVLH (x radial, y along-track, z orbit normal), origin the chaser's centre of mass",
        "sample_count": total,
        "offset": first,
        "returned": end - first,
        "units": {name: unit_of(name) for name in columns},
    }
    yield json.dumps(head)[:-1] + ', "columns": {'
    for number, (name, values) in enumerate(columns.items()):
        yield ("" if number == 0 else ", ") + json.dumps(name) + ": ["
        for start in range(first, end, CHUNK):
            piece = json.dumps(values[start : min(start + CHUNK, end)].tolist(), allow_nan=False)[1:-1]
            yield piece if start == first else ", " + piece
        yield "]"
    yield "}}"


def timeseries_csv(blob: bytes, offset: int = 0, limit: int | None = None) -> Iterator[str]:
    """CSV with a header of column names, in pieces; floats with 17 significant digits (exact round trip)."""
    columns = timeseries_columns(blob)
    names = list(columns)
    _total, first, end = page_of(columns, offset, limit)
    yield ",".join(names) + "\n"
    for start in range(first, end, CHUNK):
        stop = min(start + CHUNK, end)
        table = np.column_stack([np.asarray(columns[name][start:stop], dtype=np.float64) for name in names])
        buffer = io.StringIO()
        np.savetxt(buffer, table, delimiter=",", fmt="%.17g")
        yield buffer.getvalue()


def snapshots_json(simulation_id: str, blob: bytes) -> dict:
    data = arrays.decode(blob)
    points = np.round(data["points"].astype(np.float64), 6)
    return {
        "simulation_id": simulation_id,
        "frame": "LVLH, origin the chaser's centre of mass",
        "units": {"time": "s", "points": "m"},
        "time": data["time"].tolist(),
        "points": points.tolist(),
        "polylines": data["polylines"].tolist(),
    }
