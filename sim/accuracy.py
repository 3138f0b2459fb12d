"""The accuracy guarantee of a run: when a result counts as converged, the automatic refinement of the step,
and the optional error bar (``numerics.verify``).

The limits are those of the metrics against the same scenario at a 4x smaller step: 0.5 % for the area and
the effective period, 1 % for the deployment time and the travelling distance (``METRIC_LIMITS``).

An engine judges its own result (:meth:`sim.engines.Engine.judge`): the mass-spring engine by its energy
balance, scaled by how strongly the effective period amplifies an error of the area (``period_condition``);
the ANCF engine, whose generalised-alpha scheme dissipates energy on purpose, cannot judge from the balance
and says so (``None``) unless the run is verified. ``numerics.verify`` reruns at half the step and stores the
relative change of each metric; a verified result is converged if every change is within its limit.
"""

from __future__ import annotations

import math

import numpy as np

METRIC_LIMITS = {
    "max_area": 0.005,
    "effective_period": 0.005,
    "deployment_time": 0.01,
    "travelling_distance": 0.01,
}
"""Largest relative difference of each metric from the same run at a 4x smaller step that counts as
converged [-]."""

ENERGY_TOLERANCE = 0.005
"""Mass-spring engine: largest energy-balance error, over the initial kinetic energy, of a converged run,
divided by the effective period's condition number (:func:`period_condition`) [-]. Calibrated on converged
runs (docs/simulation.md): at 0.005 the baseline and the damping, diameter and mesh reproductions agree with a
4x smaller step within ``METRIC_LIMITS``."""

MAX_REFINEMENTS = 2
"""Halvings of the step the automatic step takes at most to meet the engine's accuracy criterion [-]."""


def period_condition(time: np.ndarray, area: np.ndarray, area_rate: np.ndarray, threshold: float,
                     start: float | None, end: float | None, period: float) -> float:
    """How much the effective period amplifies a relative error of the area [-]: a crossing of the threshold
    at rate dA/dt moves by (A_th / |dA/dt|) eps for an area error A_th eps, so
    cond = A_th (1/|dA/dt|_start + 1/|dA/dt|_end) / T. 1 for an absent window."""
    if start is None or period <= 0.0:
        return 1.0
    total = 0.0
    for crossing in (start, end):
        if crossing is None or crossing <= time[0]:
            continue
        rate = abs(float(np.interp(crossing, time, area_rate)))
        total += threshold / max(rate, 1e-12)
    return max(1.0, total / period)


def relative_changes(coarse: dict, fine: dict) -> dict[str, float]:
    """Relative change of each of the four metrics from ``coarse`` to ``fine`` (metric dicts) [-]."""
    out = {}
    for name in METRIC_LIMITS:
        a, b = float(coarse[name]), float(fine[name])
        out[name] = 0.0 if a == b else abs(a - b) / max(abs(b), 1e-300)
    return out


def within_limits(changes: dict[str, float]) -> bool:
    """Whether every change is finite and within its limit of ``METRIC_LIMITS``."""
    return all(math.isfinite(changes[name]) and changes[name] <= limit for name, limit in METRIC_LIMITS.items())
