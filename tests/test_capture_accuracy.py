"""The capture figures of a result carry their estimated error (sim.accuracy.CAPTURE_FIGURES).

The defect: a capture run said converged, and returned its first contact, contact force, target delta-v and
final spin without a word on how well they were determined, while the runs it was compared with moved some of them
by 10-37 % (the baseline net against a sphere at 4.5 m, refined to 5e-5 s: peak contact force 3951 N against
4423 N, final spin 0.0074 against 0.0069 and 0.0096 rad/s; the 5 x 5 net below: peak force 37 %, area at
first contact 26 %; docs/simulation.md). ``converged`` covers the four deployment metrics
and the capture outcome only; each capture figure now reports its change to the runs the result was compared
with, in ``metrics.estimated_error`` (and on verification in ``metrics.numerical_error``), shown by
``tethernet run`` and on the run page.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from sim import Scenario, simulate
from sim.accuracy import ABSENT_CHANGE, CAPTURE_FIGURES, METRIC_LIMITS, relative_changes
from sim.cli import metrics_table
from tests.test_capture_work import SMALL_CAPTURE


def test_a_capture_result_reports_each_capture_figures_change_to_its_companion(recorded_runs):
    result = simulate(Scenario.model_validate(SMALL_CAPTURE))
    runs = recorded_runs
    m = result.metrics
    assert m.first_contact_time is not None, "the case must make contact"
    assert m.estimated_error is not None
    # The runs the result was compared with: its companion (the run after it) and the run it refines, if any.
    index = next(i for i, run in enumerate(runs) if run is result)
    compared = [runs[index + 1]]
    if m.step_refinements:
        compared += [run for run in runs[:index] if run.scenario.bullets.speed == result.scenario.bullets.speed][-1:]
    for name in ("first_contact_time", "area_at_first_contact", "target_delta_v", "peak_contact_force",
                 "contact_points_max", "target_spin_final"):
        changes = [abs(getattr(other.metrics, name) - getattr(m, name)) / abs(getattr(m, name)) for other in compared]
        assert name in m.estimated_error, name
        # Never below the largest change to a run it was compared with (a coarser companion: the change itself).
        assert m.estimated_error[name] == pytest.approx(max(changes), rel=1e-9) or (
            m.estimated_error[name] > max(changes)), (name, m.estimated_error[name], changes)
    assert any(m.estimated_error[name] > 0.0 for name in CAPTURE_FIGURES if name in m.estimated_error)
    # The figures have no limit: the claim is still the four metrics' (and the outcome's).
    if m.converged:
        assert all(m.estimated_error[name] <= limit for name, limit in METRIC_LIMITS.items())


def test_the_run_table_shows_the_capture_figures_estimated_errors():
    result = simulate(Scenario.model_validate(SMALL_CAPTURE))
    table = metrics_table(result)
    line = next(row for row in table.splitlines() if row.startswith("peak contact force"))
    assert f"estimated error {100 * result.metrics.estimated_error['peak_contact_force']:.2f} %, no limit" in line
    line = next(row for row in table.splitlines() if row.startswith("first contact"))
    assert "estimated error" in line and "no limit" in line
    line = next(row for row in table.splitlines() if row.startswith("capture "))
    assert line.endswith("(confirmed by the runs compared with it)") == result.metrics.capture_outcome_confirmed, line
    line = next(row for row in table.splitlines() if row.startswith("contact points (max)"))
    estimated = result.metrics.estimated_error["contact_points_max"]
    assert f"{result.metrics.contact_points_max} (estimated error {100 * estimated:.2f} %, no limit)" in line, line


def test_a_deployment_only_result_has_no_capture_figures_in_its_estimate():
    coarse = {name: 1.0 for name in METRIC_LIMITS} | {name: None for name in CAPTURE_FIGURES}
    fine = {name: 1.01 for name in METRIC_LIMITS} | {name: None for name in CAPTURE_FIGURES}
    assert set(relative_changes(coarse, fine)) == set(METRIC_LIMITS)


def test_a_figure_that_one_run_has_and_the_other_not_is_reported_undetermined():
    """A graze in the companion only (the result passed the target untouched): its first contact is not
    determined, and the estimate says so instead of leaving the figure out."""
    coarse = {name: 1.0 for name in METRIC_LIMITS} | {name: None for name in CAPTURE_FIGURES}
    fine = dict(coarse, first_contact_time=0.84, peak_contact_force=12.0)
    changes = relative_changes(coarse, fine)
    assert changes["first_contact_time"] == changes["peak_contact_force"] == ABSENT_CHANGE
    assert "target_delta_v" not in changes


def test_the_largest_estimate_covers_a_figure_only_some_comparisons_have():
    from sim.simulation import _largest

    one = {name: 1e-4 for name in METRIC_LIMITS} | {"first_contact_time": 2e-3}
    two = {name: 2e-4 for name in METRIC_LIMITS}
    largest = _largest([two, one])
    assert largest["first_contact_time"] == 2e-3 and largest["max_area"] == 2e-4


def test_the_figures_take_the_metrics_richardson_floor():
    from sim.simulation import estimated_errors

    def fake(step, force):
        values = {name: 1.0 for name in METRIC_LIMITS} | {name: None for name in CAPTURE_FIGURES}
        values["peak_contact_force"] = force
        metrics = SimpleNamespace(model_dump=lambda: values)
        return SimpleNamespace(stats=SimpleNamespace(time_step=step), metrics=metrics)

    assert estimated_errors(fake(1.0, 100.0), fake(2.0, 110.0), order=4)["peak_contact_force"] == pytest.approx(0.1)


def test_a_result_without_contact_beside_a_companion_with_one_is_reported_undetermined():
    """The defect: a run that passed the target untouched reports a contact force, delta-v and spin of zero (not
    None); beside a companion that grazed it, each change was divided by that zero's floor of 1e-300, and the
    result's estimated error of its contact force read 3e303 (the reverse order gave 1.0). A figure that is zero in
    one run and not in the other is not determined, whichever run it is, and says so as an absent one does."""
    untouched = {name: 1.0 for name in METRIC_LIMITS} | {
        "first_contact_time": None, "area_at_first_contact": None, "captured_time": None,
        "peak_contact_force": 0.0, "target_delta_v": 0.0, "target_spin_final": 0.02,
    }
    grazed = dict(untouched, first_contact_time=0.84, area_at_first_contact=60.0, peak_contact_force=3.0e3,
                  target_delta_v=1.5e-3, target_spin_final=0.021)
    for coarse, fine in ((grazed, untouched), (untouched, grazed)):
        changes = relative_changes(coarse, fine)
        for name in ("first_contact_time", "peak_contact_force", "target_delta_v"):
            assert changes[name] == ABSENT_CHANGE, (name, changes[name])
        assert changes["target_spin_final"] == pytest.approx(abs(0.021 - 0.02) / fine["target_spin_final"])


def test_the_result_says_whether_the_runs_compared_with_it_reached_its_capture_outcome(recorded_runs):
    result = simulate(Scenario.model_validate(SMALL_CAPTURE))
    index = next(i for i, run in enumerate(recorded_runs) if run is result)
    compared = [recorded_runs[index + 1]] + (recorded_runs[index - 1:index] if result.metrics.step_refinements else [])
    agree = all(run.metrics.capture_outcome == result.metrics.capture_outcome for run in compared)
    assert result.metrics.capture_outcome_confirmed is agree
    assert agree, "the case's companion reaches the same outcome"

    unchecked = simulate(Scenario.model_validate({**SMALL_CAPTURE, "numerics": {**SMALL_CAPTURE["numerics"],
                                                                                "auto_step": False}}))
    assert unchecked.metrics.capture_outcome is not None and unchecked.metrics.capture_outcome_confirmed is None
    deployment = simulate(Scenario.model_validate({"net": {"knots_per_side": 5}, "numerics": {"t_end": 0.8}}))
    assert deployment.metrics.capture_outcome_confirmed is None


def test_a_companion_with_another_outcome_leaves_the_outcome_unconfirmed(monkeypatch):
    """The companion (every run after the first) reports another outcome: the result is neither converged nor
    confirmed, whatever its refinements give."""
    import importlib

    module = importlib.import_module("sim.simulation")
    original, calls = module.run, []

    def contrary(scenario, make_stepper, progress=None):
        run = original(scenario, make_stepper, progress)
        calls.append(run)
        if len(calls) % 2 == 0:  # the companions (result, companion, refined result, its companion, ...)
            run.metrics.capture_outcome = "bounced" if run.metrics.capture_outcome != "bounced" else "passed"
        return run

    monkeypatch.setattr(module, "run", contrary)
    result = simulate(Scenario.model_validate(SMALL_CAPTURE))
    assert result.metrics.capture_outcome_confirmed is False and result.metrics.converged is False
