"""Time series and snapshots of a succeeded run, decoded from their compressed archives."""

from __future__ import annotations

import io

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


def timeseries_json(simulation_id: str, blob: bytes) -> dict:
    columns = timeseries_columns(blob)
    return {
        "simulation_id": simulation_id,
        "frame": "LVLH (x radial, y along-track, z orbit normal), origin the chaser's centre of mass",
        "sample_count": int(len(columns["time"])) if "time" in columns else 0,
        "units": {name: unit_of(name) for name in columns},
        "columns": {name: values.tolist() for name, values in columns.items()},
    }


def timeseries_csv(blob: bytes) -> str:
    """CSV with a header of column names; floats with 17 significant digits (exact round trip)."""
    columns = timeseries_columns(blob)
    names = list(columns)
    table = np.column_stack([np.asarray(columns[name], dtype=np.float64) for name in names])
    buffer = io.StringIO()
    np.savetxt(buffer, table, delimiter=",", fmt="%.17g", header=",".join(names), comments="")
    return buffer.getvalue()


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
