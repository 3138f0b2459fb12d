"""Every run :func:`sim.simulate` makes reports progress, the companion and verification runs of the
accuracy guarantee included: the service's workers renew their job's lease from it, and a run that went
silent for longer than the lease was taken as lost (a capture campaign's member failed after three
attempts while its companion run went on)."""

from __future__ import annotations

import importlib

from sim import Scenario, simulate

simulate_module = importlib.import_module("sim.simulation")  # the package's ``simulate`` is the function


def test_every_run_of_the_accuracy_guarantee_reports_progress(monkeypatch):
    runs = []
    real_run = simulate_module.run

    def recording_run(scenario, make_stepper, progress=None):
        runs.append(progress)
        return real_run(scenario, make_stepper, progress)

    monkeypatch.setattr(simulate_module, "run", recording_run)
    scenario = Scenario.model_validate({"net": {"knots_per_side": 5},
                                        "numerics": {"t_end": 0.5, "verify": True, "snapshot_count": 0}})
    calls = []
    simulate(scenario, progress=calls.append)
    assert len(runs) >= 2, "verify makes a second run at half the step"
    assert all(progress is not None for progress in runs), runs
    assert calls == sorted(calls), "the fraction a user sees never goes back"
    first_run_calls = round(0.5 / 0.05)  # a report every 50 ms of simulated time
    assert len(calls) > first_run_calls, "the later runs report too (the lease is renewed from them)"
