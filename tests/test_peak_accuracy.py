"""The largest tension and strain of a result carry their estimated error (sim.accuracy.PEAK_FIGURES).

The defect: every result returned its largest cable tension (stored as an indexed column, sortable, in the
campaign's sensitivity table) as a plain number, while it is a maximum over the step starts of a whipping
cable's spike that the last bits of the arithmetic move. Measured: the 35 deg sweep end's largest tension was
9.7 % apart between an Intel Emerald Rapids and an AMD EPYC (the same code at the same step: the kernel pins,
docs/simulation.md), and its companion run moves it by 18 % (the baseline's by 22 %), while the same result
said converged. ``converged`` still covers the four deployment metrics only; the two peak figures now report
their change to the runs the result was compared with, as the capture figures do, in
``metrics.estimated_error`` (on verification in ``metrics.numerical_error``: tests/test_sim_accuracy.py), shown by
``tethernet run`` and on the run page (tests/browser/test_dashboard.py).
"""

from __future__ import annotations

from sim import Scenario, simulate
from sim.accuracy import METRIC_LIMITS
from sim.cli import metrics_table

PEAK_FIGURES = ("peak_tension", "peak_strain")

# The shooting angle's sweep end (35 deg): converged at 1e-4 s, about 1 s of CPU for the result and its companion.
ANGLE_35 = {"bullets": {"shooting_angle": 35.0}}


def test_a_result_reports_its_largest_tension_and_strains_change_to_its_companion(recorded_runs):
    result = simulate(Scenario.model_validate(ANGLE_35))
    m = result.metrics
    assert m.estimated_error is not None, "the case must be compared with a companion"
    index = next(i for i, run in enumerate(recorded_runs) if run is result)
    compared = [recorded_runs[index + 1]]
    if m.step_refinements:
        compared.append(recorded_runs[index - 1])
    for name in PEAK_FIGURES:
        changes = [abs(getattr(other.metrics, name) - getattr(m, name)) / getattr(m, name) for other in compared]
        assert name in m.estimated_error, name
        # Never below the largest change to a run it was compared with.
        assert m.estimated_error[name] >= max(changes) * (1 - 1e-12), (name, m.estimated_error[name], changes)
        # What made it a defect: the companion moves the figure far beyond the four metrics' limits.
        assert max(changes) > 0.01, (name, changes)
    # No limit: the claim stays the four metrics'.
    if m.converged:
        assert all(m.estimated_error[name] <= limit for name, limit in METRIC_LIMITS.items())


def test_the_run_table_shows_the_peak_figures_estimated_errors():
    result = simulate(Scenario.model_validate(ANGLE_35))
    table = metrics_table(result).splitlines()
    tension = next(row for row in table if row.startswith("peak tension"))
    assert f"estimated error {100 * result.metrics.estimated_error['peak_tension']:.2f} %, no limit" in tension
    strain = next(row for row in table if row.startswith("peak strain"))
    assert f"estimated error {100 * result.metrics.estimated_error['peak_strain']:.2f} %, no limit" in strain
