"""The accuracy guarantee of a run: when a result counts as converged, the automatic refinement of the step,
and the optional error bar (``numerics.verify``).

The limits are those of the metrics against the same scenario at a 4x smaller step: 0.5 % for the area and
the effective period, 1 % for the deployment time and the travelling distance (``METRIC_LIMITS``).

A result is converged when a **companion run** agrees with it: each metric's estimated error
(:func:`sim.simulation.estimated_errors`) within its limit. The engine pre-checks its result
(:meth:`sim.engines.Engine.judge`: the mass-spring energy balance, light damping, incomplete metrics). The
companion differs from the result in two ways (:func:`sim.simulation.companion_scenario`):

- **its step**, exactly (:meth:`sim.engines.Engine.companion_step`): for the mass-spring engine the shortest
  step at least ``2^(1/p)`` times the result's (p the integrator's order, 4 for RK4), where the Richardson
  scale ``1 / (r^p - 1)`` is 1, else half the step;
- **the sensitivity probe**: the bullets' speed times ``1 + SENSITIVITY_PROBE``. The folded net is
  sensitive after the peak: the effective period, a duration above an area threshold, moves with the whole
  falling branch of the area curve, and tiny input changes move it by more than its limit (measured on a
  5 x 5 net with a 0.5 mm cable and 0.2 kg bullets: 1e-7 relative changes of the speed move it by 2.3 %;
  the baseline: up to 0.8 % for 1e-7 to 1e-6). Steps of 2x, 1x and 0.5x can all stay on the same branch of
  that motion (the same net: within 0.6 % of each other, 2.7 % off a 4x smaller step), so a step change
  alone does not show it; the probe does.

Each metric's estimated error is its change to the companion scaled by Richardson's factor, **but never
below the change itself** (a change from the probe does not shrink with the step); a refined result must
agree with the run it refines as well (a second sample, free). A run with a target must also reach the same
capture outcome as its companion (:func:`same_capture`). The ANCF engine, whose generalised-alpha scheme
dissipates energy on purpose, has no companion rule and says not converged unless verified.
``numerics.verify`` reruns at half the step and stores the relative change of each metric; a verified result
is converged if every change is within its limit (and, with a target, the outcome is the same).

The metrics are read from the stored samples (``numerics.output_interval``), which no step change touches, so
each result also carries each metric's **sampling error** (:func:`sampling_errors`): its change when read from
every other sample. A result is converged only if these are within the limits too: the companion runs at the
result's sampling, so without it a peak spread over a few samples (a light, fast bullet's 5 ms deployment at the
default 1 ms sampling: the deployment time 15 % off) agreed with its companion and was called converged.

The guarantee is statistical where the net is sensitive: a metric that the net's sensitivity moves by about
its limit can agree with the companion by chance and still differ from a 4x finer run (measured in
docs/simulation.md: no false claim among the 32 sampled draws and the paper's cases).
"""

from __future__ import annotations

import math

import numpy as np

from sim.metrics import deployment_metrics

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


PEAK_FIGURES = ("peak_tension", "peak_strain")
"""The largest cable tension and strain of a run, whose relative change to the runs a result is compared with is
reported beside the four metrics' (``metrics.estimated_error``, ``metrics.numerical_error``). They have no limit
and do not decide ``converged``. Each is a maximum over the step starts of a whipping cable's spike, which the
last bits of the arithmetic move: on an Intel Emerald Rapids the 35 deg sweep end's largest tension was 9.7 %
from an AMD EPYC's, the same code at the same step (docs/simulation.md, *Per CPU type*), while the result said
nothing of how well it was determined; the companion's probe measures that sensitivity."""

CAPTURE_FIGURES = (
    "first_contact_time",
    "area_at_first_contact",
    "captured_time",
    "target_delta_v",
    "peak_contact_force",
    "contact_points_max",
    "target_spin_final",
)
"""Figures of the capture outcome (:mod:`sim.capture`) whose relative change to the runs a result is compared
with is reported beside the four metrics' (``metrics.estimated_error``, ``metrics.numerical_error``). They have
no limit and do not decide ``converged``: the outcome does (:func:`same_capture`). Measured on the baseline
net against a sphere at 4.5 m (docs/simulation.md): the first contact and the area then move by 0.1 % or less
between the run and its companion, the largest contact force (a maximum over the step starts) and the final
spin by 10 % or more, and the most contact points at once by 0-27 % (8 to 11 points in the four runs of the
accuracy plan; twenty-second session), so each carries its own estimate."""

ABSENT_CHANGE = 1.0
"""Relative change reported for a capture figure that one of the two runs has and the other has not (a contact
in one run only), or that is zero in one run only (a run that made no contact has a contact force and a
delta-v of zero) [-]: the figure is not determined."""


def _relative_change(a: float, b: float) -> float:
    """``|a - b|`` relative to ``b``; ``ABSENT_CHANGE`` where ``b`` alone is zero, as where ``a`` alone is (a
    quotient by zero's floor read 3e303 for a contact force that one run had and the other not)."""
    if a == b:
        return 0.0
    return ABSENT_CHANGE if b == 0.0 else abs(a - b) / abs(b)


def relative_changes(coarse: dict, fine: dict) -> dict[str, float]:
    """Relative change of each of the four metrics from ``coarse`` to ``fine`` (metric dicts) [-], and of each
    figure without a limit (``PEAK_FIGURES``, ``CAPTURE_FIGURES``) that either run has (``ABSENT_CHANGE`` if
    only one has it)."""
    out = {name: _relative_change(float(coarse[name]), float(fine[name])) for name in METRIC_LIMITS}
    for name in PEAK_FIGURES + CAPTURE_FIGURES:
        a, b = coarse.get(name), fine.get(name)
        if a is None and b is None:
            continue
        out[name] = ABSENT_CHANGE if a is None or b is None else _relative_change(float(a), float(b))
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


def sampling_errors(time, area, area_rate, com, com_velocity, found, **definition) -> dict[str, float]:
    """Each of the four metrics' relative change [-] when it is read from every other sample instead of all of
    them (the larger of the two halves, each kept from the shot on): what the sampling costs it, an
    over-estimate for a curve the samples resolve (Hermite crossings are fourth order in the spacing, the peak's
    parabola second: doubling the spacing multiplies their error by 3-15), of the order of the error where they
    do not. ``found`` is :func:`sim.metrics.deployment_metrics` of all samples, ``definition`` the keyword
    arguments it was given (designed area, fractions, peak window; :func:`sim.driver.metric_definition`), or the
    result's metrics, which carry the same figures; the arrays are its inputs.

    Measured on 3,000-sample runs (1 ms): the baseline and the paper's sweep ends 6e-5 or less for every metric;
    a 1 g bullet at 200 m/s (a 5 ms deployment) 18 % for the deployment time, whose error against 1e-5 s
    sampling is 15 %; the baseline at 0.1 s sampling 2 % (its error 1.2 %)."""
    halves = (np.arange(0, time.size, 2), np.concatenate([[0], np.arange(1, time.size, 2)]))
    worst = dict.fromkeys(METRIC_LIMITS, 0.0)
    for kept in halves:
        if kept.size < 3:  # too few samples to read a peak from: the sampling is not resolved at all
            return dict.fromkeys(METRIC_LIMITS, ABSENT_CHANGE)
        half = deployment_metrics(time[kept], area[kept], area_rate[kept], com[kept], com_velocity[kept], **definition)
        for name in METRIC_LIMITS:
            worst[name] = max(worst[name], _relative_change(getattr(half, name), getattr(found, name)))
    return worst
