"""The accuracy guarantee of a run: when a result counts as converged, the automatic refinement of the step,
and the optional error bar (``numerics.verify``).

The limits are those of the metrics against the same scenario at a 4x smaller step: 0.5 % for the area and
the effective period, 1 % for the deployment time and the travelling distance (``METRIC_LIMITS``).

A result is converged when a companion run at another step (coarser where the stability limit allows)
changes no metric by more than its limit, scaled to the finer run's error by the integrator's order
(:func:`sim.simulate.estimated_errors`); the engine pre-checks its result (:meth:`sim.engines.Engine.judge`:
the mass-spring energy balance, light damping, incomplete metrics). The ANCF engine, whose generalised-alpha
scheme dissipates energy on purpose, has no companion rule and says not converged unless verified.
``numerics.verify`` reruns at half the step and stores the relative change of each metric; a verified result
is converged if every change is within its limit.
"""

from __future__ import annotations

import math

METRIC_LIMITS = {
    "max_area": 0.005,
    "effective_period": 0.005,
    "deployment_time": 0.01,
    "travelling_distance": 0.01,
}
"""Largest relative difference of each metric from the same run at a 4x smaller step that counts as
converged [-]."""

ENERGY_TOLERANCE = 0.01
"""Mass-spring engine: energy-balance error, over the initial kinetic energy, above which a run is refined
before it is compared with a companion run (no step with a larger error was found converged) [-]."""

SENSITIVITY_PROBE = 1e-6
"""Relative perturbation of the bullets' speed in a companion run [-]: far below the precision of any input
(20 m/s to 20 um/s), so a well-conditioned metric moves by ~1e-6 under it, while a metric that the folded
net's sensitivity moves by more than its limit shows it (see the module docstring)."""

MAX_REFINEMENTS = 2
"""Halvings of the step the automatic step takes at most to meet the engine's accuracy criterion [-]."""


def relative_changes(coarse: dict, fine: dict) -> dict[str, float]:
    """Relative change of each of the four metrics from ``coarse`` to ``fine`` (metric dicts) [-]."""
    out = {}
    for name in METRIC_LIMITS:
        a, b = float(coarse[name]), float(fine[name])
        out[name] = 0.0 if a == b else abs(a - b) / max(abs(b), 1e-300)
    return out


def same_capture(result_metrics, companion_metrics) -> bool:
    """A run with a target (:mod:`sim.capture`): whether its companion reached the same capture outcome
    (captured, passed, bounced or undecided); always true without a target. The captured time is decided on
    the rule's ``CHECK_INTERVAL`` grid (10 ms), too coarse for a relative limit, so only the outcome is
    compared."""
    return result_metrics.capture_outcome == companion_metrics.capture_outcome


def within_limits(changes: dict[str, float]) -> bool:
    """Whether every change is finite and within its limit of ``METRIC_LIMITS``."""
    return all(math.isfinite(changes[name]) and changes[name] <= limit for name, limit in METRIC_LIMITS.items())
