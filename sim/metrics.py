"""The deployment metrics of SPEC section 7, from sampled bullet and centre-of-mass trajectories.

Plain functions over arrays: they know nothing of engines, so they serve both engines and can be tested on
synthetic curves.

Definitions
-----------
- Area ``A = |d1 x d2| / 2`` of the two bullet diagonals; its rate ``A'`` follows exactly from the bullet
  velocities, so peaks and crossings are located by cubic Hermite interpolation between samples (fourth
  order in the sample spacing), not on the sample grid.
- First expansion: from the shot until the area, after peaking, falls back below the effective threshold
  (if it had exceeded it) or below ``stop_fraction`` of its peak.
- Maximum area: the largest area in the first expansion (Hermite-refined).
- Deployment time ``t_d``: the peak of the first expansion, located as the vertex of a least-squares
  parabola through the samples whose area lies within ``peak_window`` (a fraction, default 0.2 %) of the
  maximum. The peak is flat (the default net stays within 0.1 m^2 of its maximum for ~20 ms) and carries
  small cable-vibration wiggles; the fit averages wiggles smaller than the window, so ``t_d`` does not jump
  between neighbouring wiggle crests when the step or the sampling changes.
- Travelling distance ``|r_cm(t_d) - r_cm(0)|``; effective period: length of the first interval with the
  area above ``effective_area_fraction`` of the designed area (0 if never reached).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def bullet_area(bullets: np.ndarray) -> np.ndarray:
    """Area spanned by four bullets, (T, 4, 3) in cyclic order -> (T,) [m^2]."""
    d1 = bullets[:, 2] - bullets[:, 0]
    d2 = bullets[:, 3] - bullets[:, 1]
    return 0.5 * np.linalg.norm(np.cross(d1, d2), axis=-1)


def bullet_area_rate(bullets: np.ndarray, bullet_velocities: np.ndarray) -> np.ndarray:
    """Exact time derivative of :func:`bullet_area` from positions and velocities -> (T,) [m^2/s]."""
    d1 = bullets[:, 2] - bullets[:, 0]
    d2 = bullets[:, 3] - bullets[:, 1]
    d1_dot = bullet_velocities[:, 2] - bullet_velocities[:, 0]
    d2_dot = bullet_velocities[:, 3] - bullet_velocities[:, 1]
    normal = np.cross(d1, d2)
    norm = np.linalg.norm(normal, axis=-1)
    safe = np.where(norm > 0.0, norm, 1.0)
    rate = np.cross(d1_dot, d2) + np.cross(d1, d2_dot)
    return np.where(norm > 0.0, 0.5 * np.sum(normal * rate, axis=-1) / safe, 0.0)


def _hermite_value(t0, t1, y0, y1, dy0, dy1, t):
    h = t1 - t0
    tau = (t - t0) / h
    return (
        (2 * tau**3 - 3 * tau**2 + 1) * y0
        + (tau**3 - 2 * tau**2 + tau) * h * dy0
        + (-2 * tau**3 + 3 * tau**2) * y1
        + (tau**3 - tau**2) * h * dy1
    )


def hermite(time: np.ndarray, value: np.ndarray, rate: np.ndarray, t: float) -> np.ndarray:
    """Cubic Hermite interpolation of a sampled signal (value and its rate) at time ``t``."""
    i = int(np.clip(np.searchsorted(time, t) - 1, 0, time.size - 2))
    return _hermite_value(time[i], time[i + 1], value[i], value[i + 1], rate[i], rate[i + 1], t)


def first_expansion_end(area: np.ndarray, threshold: float, stop_fraction: float) -> int | None:
    """Index of the first sample at which the first expansion is over, or None if it is still going on.

    Over means: after the running peak, the area has fallen below ``threshold`` having been above it,
    or below ``stop_fraction`` of the running peak.
    """
    running_peak = np.maximum.accumulate(area)
    above = np.maximum.accumulate(area > threshold)
    fallen_below_threshold = above & (area < threshold) & (area < running_peak)
    fallen_from_peak = area < stop_fraction * running_peak
    over = np.flatnonzero(fallen_below_threshold | fallen_from_peak)
    return int(over[0]) if over.size else None


@dataclass
class DeploymentMetrics:
    max_area: float
    deployment_time: float
    travelling_distance: float
    effective_period: float
    effective_start: float | None
    effective_end: float | None
    effective_threshold: float
    peak_found: bool
    """False if the run ended before the area peaked: the figures are then those at the last sample."""


def _crossing(time, area, rate, i, level):
    """Time in [t_i, t_i+1] where the Hermite-interpolated area equals ``level``."""
    f = lambda t: _hermite_value(time[i], time[i + 1], area[i], area[i + 1], rate[i], rate[i + 1], t) - level  # noqa: E731
    if f(time[i]) == 0.0:
        return float(time[i])
    if np.sign(f(time[i])) == np.sign(f(time[i + 1])):
        # The cubic dips across the level between samples without the samples showing it: linear fallback.
        return float(time[i] + (level - area[i]) / (area[i + 1] - area[i]) * (time[i + 1] - time[i]))
    from scipy.optimize import brentq  # here, not at the top: 0.3-0.7 s of CPU at import (see sim.orbit.reference)

    return float(brentq(f, time[i], time[i + 1], xtol=1e-12))


def _peak(time, area, rate, end, peak_window):
    """(maximum area, deployment time) within samples ``[0, end]``."""
    i_max = int(np.argmax(area[: end + 1]))
    # Hermite-refined maximum on the two intervals around the best sample.
    best_area, best_time = float(area[i_max]), float(time[i_max])
    for i in (i_max - 1, i_max):
        if 0 <= i < area.size - 1:
            grid = np.linspace(time[i], time[i + 1], 65)
            values = _hermite_value(time[i], time[i + 1], area[i], area[i + 1], rate[i], rate[i + 1], grid)
            k = int(np.argmax(values))
            if values[k] > best_area:
                best_area, best_time = float(values[k]), float(grid[k])
    # Vertex of the least-squares parabola through the flat top.
    level = best_area * (1.0 - peak_window)
    lo = i_max
    while lo > 0 and area[lo - 1] >= level:
        lo -= 1
    hi = i_max
    while hi < end and area[hi + 1] >= level:
        hi += 1
    while hi - lo + 1 < 5 and (lo > 0 or hi < end):
        lo, hi = max(lo - 1, 0), min(hi + 1, end)
    if hi - lo + 1 >= 3:
        t = time[lo : hi + 1]
        centre = t.mean()
        a, b, _ = np.polyfit(t - centre, area[lo : hi + 1], 2)
        if a < 0.0:
            vertex = centre - b / (2.0 * a)
            if t[0] <= vertex <= t[-1]:
                return best_area, float(vertex)
    return best_area, best_time


def deployment_metrics(
    time: np.ndarray,
    area: np.ndarray,
    area_rate: np.ndarray,
    com: np.ndarray,
    com_velocity: np.ndarray,
    designed_area: float,
    effective_area_fraction: float = 0.8,
    stop_fraction: float = 0.5,
    peak_window: float = 2e-3,
) -> DeploymentMetrics:
    """The four metrics from samples: time (T,) [s], area and its rate (T,) [m^2], [m^2/s], centre of mass
    and its velocity (T, 3) [m], [m/s]. See the module docstring for the definitions."""
    threshold = effective_area_fraction * designed_area
    end = first_expansion_end(area, threshold, stop_fraction)
    peak_found = end is not None
    if end is None:
        end = area.size - 1
        # Still expanding at the last sample? Then there is no peak yet.
        peak_found = bool(np.argmax(area) < area.size - 1 and area_rate[-1] < 0.0)
    max_area, deployment_time = _peak(time, area, area_rate, end, peak_window)

    com_at_peak = np.array(
        [hermite(time, com[:, k], com_velocity[:, k], deployment_time) for k in range(3)], dtype=float
    )
    travelling_distance = float(np.linalg.norm(com_at_peak - com[0]))

    effective_start = effective_end = None
    above = area > threshold
    if above.any():
        first = int(np.argmax(above))
        effective_start = float(time[0]) if first == 0 else _crossing(time, area, area_rate, first - 1, threshold)
        below_after = np.flatnonzero(~above[first:])
        if below_after.size:
            last = first + int(below_after[0]) - 1
            effective_end = _crossing(time, area, area_rate, last, threshold)
    if effective_start is None:
        effective_period = 0.0
    else:
        effective_period = (effective_end if effective_end is not None else float(time[-1])) - effective_start

    return DeploymentMetrics(
        max_area=max_area,
        deployment_time=deployment_time,
        travelling_distance=travelling_distance,
        effective_period=float(effective_period),
        effective_start=effective_start,
        effective_end=effective_end,
        effective_threshold=threshold,
        peak_found=peak_found,
    )


def capture_time(time: np.ndarray, com: np.ndarray, com_velocity: np.ndarray, direction: np.ndarray,
                 target_distance: float) -> float | None:
    """First time [s] at which the centre of mass reaches ``target_distance`` [m] along ``direction`` (LVLH,
    measured from the chaser), or None if it does not within the samples."""
    along = com @ direction
    rate = com_velocity @ direction
    reached = np.flatnonzero(along >= target_distance)
    if not reached.size:
        return None
    j = int(reached[0])
    if j == 0:
        return float(time[0])
    return _crossing(time, along, rate, j - 1, target_distance)
