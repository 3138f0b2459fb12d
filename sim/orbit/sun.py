"""Sun direction from the epoch (Vallado algorithm 29, the Astronomical Almanac's low-precision formula,
about 0.01 deg accurate; the Sun moves 1 deg a day, so one direction serves a whole net deployment)."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np

from sim.constants import ASTRONOMICAL_UNIT

_J2000 = datetime(2000, 1, 1, 12, 0, 0, tzinfo=UTC)


def sun_position(epoch: datetime) -> np.ndarray:
    """ECI (mean equator and equinox of date) position of the Sun [m] at ``epoch`` (UTC)."""
    if epoch.tzinfo is None:
        epoch = epoch.replace(tzinfo=UTC)
    centuries = (epoch - _J2000).total_seconds() / 86400.0 / 36525.0
    mean_longitude = math.radians(280.460 + 36000.771 * centuries)
    mean_anomaly = math.radians(357.5291092 + 35999.05034 * centuries)
    ecliptic_longitude = (
        mean_longitude
        + math.radians(1.914666471) * math.sin(mean_anomaly)
        + math.radians(0.019994643) * math.sin(2.0 * mean_anomaly)
    )
    distance_au = 1.000140612 - 0.016708617 * math.cos(mean_anomaly) - 0.000139589 * math.cos(2.0 * mean_anomaly)
    obliquity = math.radians(23.439291 - 0.0130042 * centuries)
    return (
        distance_au
        * ASTRONOMICAL_UNIT
        * np.array(
            [
                math.cos(ecliptic_longitude),
                math.cos(obliquity) * math.sin(ecliptic_longitude),
                math.sin(obliquity) * math.sin(ecliptic_longitude),
            ]
        )
    )
