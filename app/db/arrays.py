"""Compact storage of numpy arrays: a deflate-compressed ``.npz`` archive (numpy's own format, readable by
``numpy.load(io.BytesIO(blob))`` from any tool), one named array per entry.

Time series keep float64 so that CSV and JSON give the worker's numbers exactly; snapshot points are
stored as float32 (about 0.1 mm at 1 km, plenty for 3D views) to halve their size.
"""

from __future__ import annotations

import io

import numpy as np

ENCODING = "npz-deflate"


def encode(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{name: np.ascontiguousarray(value) for name, value in arrays.items()})
    return buffer.getvalue()


def decode(blob: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as archive:
        return {name: archive[name] for name in archive.files}
